"""Transcript normalisation (numbers, punctuation, case) and pronunciations (CMU + fallback)."""

import pytest

from fdl_addon.engine.errors import FDLInputError
from fdl_addon.engine.lipsync.pronounce import ARPABET, letter_to_sound, pronunciations, spell
from fdl_addon.engine.lipsync.text import cardinal, normalise, number_words, read_transcript


def spoken(text):
    return [w.spoken for w in normalise(text)]


@pytest.mark.parametrize("token, words", [
    ("42", "forty two"), ("0", "zero"), ("13", "thirteen"), ("100", "one hundred"),
    ("1,000,000", "one million"), ("3.5", "three point five"), ("-7", "minus seven"),
    ("21st", "twenty first"), ("12th", "twelfth"), ("1984", "nineteen eighty four"),
    ("2005", "two thousand five"), ("2000", "two thousand"), ("10:30", "ten thirty"),
    ("007", "zero zero seven"), ("123456", "one hundred twenty three thousand four hundred fifty six"),
])
def test_numbers_are_spoken(token, words):
    assert " ".join(number_words(token)) == words


def test_cardinal_has_no_and_and_handles_big_numbers():
    assert cardinal(101) == ["one", "hundred", "one"]
    assert cardinal(2_000_017) == ["two", "million", "seventeen"]


def test_punctuation_case_and_symbols():
    words = normalise('"Hello," she said -- it\'s 50% off! Lip-sync & $5.50... (OK?)')
    assert [w.text for w in words] == ["Hello", "she", "said", "it's", "50%", "off", "Lip-sync", "&",
                                       "$5.50", "OK"]
    assert [w.spoken for w in words] == [("hello",), ("she",), ("said",), ("it's",), ("fifty", "percent"),
                                         ("off",), ("lip", "sync"), ("and",),
                                         ("five", "dollars", "fifty"), ("ok",)]
    assert words[-1].upper and not words[0].upper


def test_accents_fold_for_lookup_but_spelling_is_kept():
    [word] = normalise("Café")
    assert word.text == "Café" and word.spoken == ("cafe",)


def test_read_transcript_errors_name_the_file(tmp_path):
    empty = tmp_path / "empty.txt"
    empty.write_text(" ... -- !\n")
    with pytest.raises(FDLInputError, match="no words") as err:
        read_transcript(empty)
    assert str(empty) in str(err.value)
    binary = tmp_path / "b.txt"
    binary.write_bytes(b"\x00\x01RIFF")
    with pytest.raises(FDLInputError, match="not a text file"):
        read_transcript(binary)
    with pytest.raises(FDLInputError, match="cannot read"):
        read_transcript(tmp_path / "missing.txt")


def test_latin1_transcript_is_read(tmp_path):
    path = tmp_path / "t.txt"
    path.write_bytes("na\xefve caf\xe9".encode("latin-1"))
    assert [w.spoken for w in read_transcript(path)] == [("naive",), ("cafe",)]


def test_dictionary_words_use_cmudict_with_variants():
    assert pronunciations("boxes")[0] == ("B", "AA", "K", "S", "AH", "Z")
    assert len(pronunciations("the")) >= 2


@pytest.mark.parametrize("word, expected", [
    ("zorblax", ("Z", "AO", "R", "B", "L", "AE", "K", "S")),
    ("blimpfish", None),
    ("lipsyncing", ("L", "IH", "P", "S", "IH", "NG", "K", "IH", "NG")),
])
def test_out_of_dictionary_words_get_a_pronunciation(word, expected):
    [pron] = pronunciations(word)
    assert pron and all(p in ARPABET for p in pron)
    if expected:
        assert pron == expected


def test_letter_rules_on_known_words():
    assert letter_to_sound("make") == ("M", "EY", "K")
    assert letter_to_sound("night") == ("N", "AY", "T")
    assert letter_to_sound("phone") == ("F", "OW", "N")
    assert letter_to_sound("church") == ("CH", "ER", "CH")


def test_acronyms_and_vowelless_tokens_are_spelled():
    assert pronunciations("fdl", upper=True) == (spell("fdl"),)
    assert spell("fdl") == ("EH", "F", "D", "IY", "EH", "L")
    assert pronunciations("xkcd")[0][:3] == ("EH", "K", "S")
