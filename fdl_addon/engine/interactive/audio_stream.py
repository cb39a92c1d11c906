"""Audio sources for live speech: the default microphone, or a recording standing in for it.

Both kinds hand blocks of :data:`BLOCK` seconds of 16 kHz mono float samples to one callback,
``sink(block)``, from their own thread, and ``sink(None)`` once when they end; the listener
(:mod:`.listen`) puts them on one queue. So a test or a benchmark that plays a file at real-time
pace (:class:`FileAudio`, ``pace=True``) runs the very code path a microphone does.

:class:`Microphone` reads the default input device (or a chosen one) through ``sounddevice``
(PortAudio). It is imported when the microphone starts, never before; when the package, the
PortAudio library or an input device is missing, starting fails with one :class:`FDLInputError`.
A device that cannot record at 16 kHz (some drivers take only their own rate: 44.1 or 48 kHz) is
opened at its default rate, and its blocks are resampled to 16 kHz by the polyphase filter that
reads recordings (:class:`~..lipsync.audio.StreamResampler`).
"""

from __future__ import annotations

import os
import threading
import time
from collections.abc import Callable

import numpy as np

from ..errors import FDLInputError
from ..lipsync.audio import StreamResampler, read_audio
from .mouth_shapes import RATE

#: Seconds of audio per block (10 ms: the classifier's hop).
BLOCK = 0.01
#: Shown when the microphone cannot be used at all; names the fix.
NO_PORTAUDIO = ("the microphone needs the sounddevice package and the PortAudio library "
                "(Debian/Ubuntu: apt install libportaudio2)")

Sink = Callable[[np.ndarray | None], None]


class FileAudio:
    """A recording played as a stream: real-time pace by default (like a microphone), or as fast
    as it is read (``pace=False``). ``speech`` is a file (anything :func:`read_audio` decodes) or
    16 kHz mono samples."""

    def __init__(self, speech: str | os.PathLike | np.ndarray, pace: bool = True, name: str | None = None):
        if isinstance(speech, np.ndarray):
            self.samples = np.asarray(speech, dtype=np.float32)
            self.name = name or "<samples>"
        else:
            self.samples = read_audio(speech).samples.astype(np.float32)
            self.name = name or os.fspath(speech)
        self.live = pace
        self.started_at: float | None = None      # perf_counter() when the first block was due
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    @property
    def duration(self) -> float:
        return len(self.samples) / RATE

    def start(self, sink: Sink) -> None:
        self._thread = threading.Thread(target=self._play, args=(sink,), name="fdl-audio-file", daemon=True)
        self.started_at = time.perf_counter()
        self._thread.start()

    def _play(self, sink: Sink) -> None:
        step = int(round(BLOCK * RATE))
        try:
            for k, at in enumerate(range(0, len(self.samples), step)):
                if self._stop.is_set():
                    break
                if self.live:                       # a block exists once its last sample is spoken
                    wait = self.started_at + (k + 1) * BLOCK - time.perf_counter()
                    if wait > 0:
                        time.sleep(wait)
                sink(self.samples[at:at + step])
        finally:
            sink(None)

    def stop(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(2.0)


def sounddevice_module():
    """``sounddevice``, or FDLInputError saying what is missing."""
    try:
        import sounddevice
    except (ImportError, OSError) as exc:     # OSError: the package is there, PortAudio is not
        raise FDLInputError(f"{NO_PORTAUDIO}: {exc}") from None
    return sounddevice


class Microphone:
    """The default input device (``device=None``) or a PortAudio device index or name, mono, handed
    on at 16 kHz (:attr:`rate`: the rate the device records at)."""

    live = True

    def __init__(self, device: int | str | None = None):
        self.device = device
        self.name = "the microphone" if device is None else f"microphone {device!r}"
        self.rate: int | None = None
        self.started_at: float | None = None
        self._stream = None
        self._sink: Sink | None = None

    def start(self, sink: Sink) -> None:
        sd = sounddevice_module()
        self._sink = sink
        try:
            stream = self._opened(sd, RATE, sink)
        except Exception as exc:  # noqa: BLE001 - PortAudioError, ValueError (no such device), ...
            own = self._own_rate(sd)
            if own in (None, RATE):
                raise self._failed(exc) from None
            try:
                stream = self._opened(sd, own, sink)
            except Exception as again:  # noqa: BLE001 - as above
                raise self._failed(again) from None
        self._stream = stream
        self.started_at = time.perf_counter()

    def _opened(self, sd, rate: int, sink: Sink):
        resampler = None if rate == RATE else StreamResampler(rate, RATE)

        def callback(indata, frames, when, status):  # PortAudio's thread
            block = indata[:, 0].copy()
            sink(block if resampler is None else resampler.push(block))
        stream = sd.InputStream(samplerate=rate, channels=1, dtype="float32", device=self.device,
                                blocksize=int(round(BLOCK * rate)), callback=callback)
        stream.start()
        self.rate = rate
        return stream

    def _own_rate(self, sd) -> int | None:
        """The device's default rate (Hz), or None if PortAudio cannot say."""
        try:
            return int(round(float(sd.query_devices(self.device, "input")["default_samplerate"])))
        except Exception:  # noqa: BLE001 - no such device, no input device, ...
            return None

    def _failed(self, exc: BaseException) -> FDLInputError:
        return FDLInputError(f"cannot open {self.name} ({' '.join(str(exc).split())}); "
                             "is one connected, and may this program use it?")

    def stop(self) -> None:
        if self._stream is not None:
            self._stream.stop()
            self._stream.close()
            self._stream = None
        if self._sink is not None:
            self._sink(None)
            self._sink = None


def open_audio(source: str | os.PathLike | FileAudio | Microphone | None, pace: bool = True):
    """A :class:`Microphone` for ``None``, ``"mic"`` or ``"microphone"``; a :class:`FileAudio` for a
    file path (FDLInputError when it cannot be decoded); an opened source as it is."""
    if isinstance(source, (FileAudio, Microphone)):
        return source
    if source is None or str(source).lower() in ("mic", "microphone"):
        return Microphone()
    return FileAudio(source, pace=pace)
