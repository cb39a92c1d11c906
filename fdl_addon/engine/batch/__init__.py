"""Batch lip-sync: a CSV manifest of dialogue lines -> one ``.fap`` and one phoneme TSV per line.

:mod:`.manifest` reads the lines, :mod:`.line` holds one line's work (settings, fingerprint,
rendering), :mod:`.executors` runs lines here, in worker processes or on a Dask cluster,
:mod:`.outputs` keeps the output folder (atomic files, fingerprints, report), :mod:`.run` ties
them together and :mod:`.cli` is the ``batch`` subcommand.
"""
