"""Reading real .fap files from other MPEG-4 tools, and the canonical writer."""

import numpy as np
import pytest
from fdltest import INTEROP

from fdl_addon.engine.errors import FapFileError
from fdl_addon.engine.fapfile import format_fap, parse_fap, read_fap_file, write_fap
from fdl_addon.engine.stream import FapStream

# file: (version, fps, frames, frame_base, animated FAPs include)
EXPECTED = {
    "xface_joy.fap": ("2.1", 25.0, 108, 0, {3, 4, 5, 23, 24, 48}),
    "xface_anger.fap": ("2.1", 25.0, 108, 0, {3, 31, 37}),
    "greta_AU Interpolation_1130.fap": ("2.1", 25.0, 1, 0, {19, 20, 21, 22}),
    "greta_1-Welcome_1.fap": ("2.1", 25.0, 1, 0, set()),
    "vreng_joy.fap": ("2.1", 10.0, 20, 0, {32, 53, 57}),
    "vreng_eyes.fap": ("2.0", 2.0, 52, 1, {19, 23, 26}),
}


@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_every_interop_file_parses(name):
    parsed = read_fap_file(INTEROP / name)
    version, fps, frames, base, some_animated = EXPECTED[name]
    assert parsed.version == version
    assert parsed.stream.fps == fps
    assert parsed.stream.n_frames == frames
    assert parsed.frame_base == base
    assert some_animated <= set(parsed.stream.animated())


def test_known_values_of_interop_files():
    joy = read_fap_file(INTEROP / "xface_joy.fap").stream
    assert [joy.values[1, n - 1] for n in (3, 4, 5, 6, 7)] == [0, 8, 10, 1, 1]
    assert "TempFile" in joy.name           # a Windows path as the header name
    greta = read_fap_file(INTEROP / "greta_AU Interpolation_1130.fap").stream
    assert greta.name == "AU Interpolation_1130.fap"          # name with a space
    assert list(greta.values[0, 18:22]) == [313, 313, 66, 66]
    welcome = read_fap_file(INTEROP / "greta_1-Welcome_1.fap").stream
    assert welcome.mask[0, 0] and welcome.viseme[0, 0] == 0   # FAP 1 as a single number
    vreng = read_fap_file(INTEROP / "vreng_joy.fap").stream
    assert vreng.values[2, 31] == 23 and vreng.values[2, 52] == 14 and vreng.values[2, 57] == -38
    eyes = read_fap_file(INTEROP / "vreng_eyes.fap").stream   # frames numbered 1..52
    assert list(eyes.values[5, 18:22]) == [1080, 1080, 600, 600]   # file frame 6
    assert eyes.values[4, 18] == 0


def _stream():
    rng = np.random.default_rng(3)
    values = np.rint(rng.normal(0, 200, (30, 68)))
    values[:, :2] = 0
    values[:, 40:45] = 0
    mask = values != 0
    mask[::7, 10] = False
    values[~mask] = 0
    s = FapStream(values, mask, 25.0, "test")
    s.mask[3, 0] = True
    s.viseme[3] = [1, 10, 32, 0]
    s.mask[4, 1] = True
    s.expression[4] = [1, 63, 6, 20, 0, 1]
    return s


def test_round_trip_is_exact_and_writing_is_stable(tmp_path):
    s = _stream()
    path = tmp_path / "out.fap"
    write_fap(s, path)
    back = read_fap_file(path).stream
    assert back.equals(s)
    assert format_fap(back, "out.fap") == path.read_text()
    first, mask_line, value_line = path.read_text().splitlines()[:3]
    assert first == "2.1 out.fap 25 30"
    assert len(mask_line.split()) == 68
    assert value_line.split()[0] == "0"


def test_canonical_layout_of_high_level_faps():
    lines = format_fap(_stream()).splitlines()
    frame3 = lines[1 + 2 * 3 + 1].split()
    assert frame3[:5] == ["3", "1", "10", "32", "0"]          # FAP 1 as 4 numbers
    frame4 = lines[1 + 2 * 4 + 1].split()
    assert frame4[:7] == ["4", "1", "63", "6", "20", "0", "1"]  # FAP 2 as 6 numbers


def test_float_values_are_rounded_in_the_file():
    s = FapStream.from_values(np.full((2, 68), 0.0))
    s.values[:, 2] = [10.4, 10.6]
    s.mask[:, 2] = True
    back = parse_fap(format_fap(s)).stream
    assert list(back.column(3)) == [10, 11]


def test_tolerant_reading_comments_fractional_rate_floats_and_gaps():
    mask = " ".join("1" if n == 3 else "0" for n in range(1, 69))
    text = (f"# made by hand\n2.1 my clip.fap 29.97 4\n\n{mask}\n0 100.5\n# a comment mid-stream\n"
            f"{mask}\n3 400\n")
    parsed = parse_fap(text, "hand.fap")
    s = parsed.stream
    assert s.fps == pytest.approx(29.97) and s.name == "my clip.fap" and s.n_frames == 4
    assert parsed.filled_frames == 2
    assert list(s.column(3)) == pytest.approx([100.5, 200.33333, 300.16667, 400], rel=1e-4)
    assert s.mask[1:3, 2].all()


@pytest.mark.parametrize("text, line, words", [
    ("", None, "empty"),
    ("2.1 x 25\n", 1, "header"),
    ("2.1 x 25 1\n0 0 1\n0\n", 2, "mask line"),
    ("2.1 x 25 1\n" + " ".join(["0"] * 67 + ["2"]) + "\n0\n", 2, "mask line"),
    ("2.1 x 25 1\n" + " ".join(["0", "0", "1"] + ["0"] * 65) + "\n0 1 2\n", 3, "values"),
    ("2.1 x 25 1\n" + " ".join(["0", "0", "1"] + ["0"] * 65) + "\n0 abc\n", 3, "number"),
    ("2.1 x 25 1\n" + " ".join(["0"] * 68) + "\n", 2, "without its value line"),
    ("2.1 x -5 1\n", 1, "frame rate"),
])
def test_malformed_files_name_the_line(text, line, words):
    with pytest.raises(FapFileError) as info:
        parse_fap(text, "bad.fap")
    assert info.value.line == line
    assert words in str(info.value)
    assert str(info.value).startswith("bad.fap")


def test_binary_and_missing_files_are_clear_errors(tmp_path):
    binary = tmp_path / "x.fap"
    binary.write_bytes(b"\x00\x01\x02garbage")
    with pytest.raises(FapFileError, match="binary"):
        read_fap_file(binary)
    with pytest.raises(FapFileError, match="file not found"):
        read_fap_file(tmp_path / "missing.fap")


def test_failed_write_leaves_no_file(tmp_path):
    s = _stream()
    s.values[0, 5] = np.nan                          # rint(nan) cannot become an integer
    target = tmp_path / "out.fap"
    with pytest.raises(ValueError, match="non-finite"):
        write_fap(s, target)
    assert list(tmp_path.iterdir()) == []


def test_written_files_get_ordinary_permissions(tmp_path):
    import os
    import stat

    path = tmp_path / "perm.fap"
    write_fap(_stream(), path)
    umask = os.umask(0)
    os.umask(umask)
    assert stat.S_IMODE(path.stat().st_mode) == 0o666 & ~umask
