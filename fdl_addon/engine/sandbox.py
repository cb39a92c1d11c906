"""A sandboxed Lua runtime for FDL scripts (lupa, Lua 5.4), with limits no script can lift.

FDL files are Lua so that scenes may compute their tables, but a scene file must not touch the
file system, run programs, reach Python, or hang the engine. Each script runs in a fresh Lua state
inside a worker process (:mod:`.luaworker`, started once and reused), which the engine kills when
the script overruns its wall-clock limit — also inside one long C call, an error handler or a
metamethod. Ctrl-C stops the wait (and the worker) at once.

The worker restricts the environment to pure functions, caps memory (:data:`MAX_MEMORY`) and
instructions, forbids ``__gc`` finalisers, and hands back the script's globals as plain Python
values (raw access, limits on depth, entries and string bytes): tables with keys 1..n become lists,
other tables dicts; functions become :class:`~.luaworker.LuaObject` placeholders.
"""

from __future__ import annotations

import atexit
import io
import os
import pickle
import queue
import re
import subprocess
import sys
import threading

from . import luaworker
from .errors import FDLScriptError
from .luaworker import HEADER, LuaObject

MAX_MEMORY = 64 * 1024 * 1024         # bytes of Lua memory per script
MAX_INSTRUCTIONS = 200_000_000        # VM instructions per script
MAX_SECONDS = 1.0                     # wall clock per script, checked by the count hook
#: Wall clock per script, enforced from outside: running, converting and closing the state.
HARD_SECONDS = MAX_SECONDS + 1.5
MAX_DEPTH = 32                        # nesting of the script's tables
MAX_ENTRIES = 1_000_000               # values in all the script's tables together
MAX_BYTES = 16 * 1024 * 1024          # bytes of all the script's strings together
_HOOK_EVERY = 10_000                  # instructions between hook calls
_START_SECONDS = 30.0                 # a worker that is not ready by then is broken
# Lua cuts chunk names to 60 characters, so scripts run under a short name mapped back to the file.
CHUNKNAME = "=FDL"

__all__ = ["Sandbox", "LuaObject", "MAX_MEMORY", "MAX_SECONDS", "HARD_SECONDS"]


class _WorkerFailed(Exception):
    """The worker process overran its time, died, or sent something it should not have: the
    script's fault, reported as ``str(exc)`` after "script stopped: "."""

_TIMEOUT = object()          # what _wait returns when no reply came in time


class _Worker:
    """The child process that runs scripts, one request at a time."""

    def __init__(self):
        # No site import (-S) for a fast start: the engine's own sys.path comes through PYTHONPATH.
        env = dict(os.environ, PYTHONPATH=os.pathsep.join(p for p in sys.path if p))
        self.proc = subprocess.Popen([sys.executable, "-S", luaworker.__file__], stdin=subprocess.PIPE,
                                     stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, env=env)
        self.owner = os.getpid()                 # a forked engine starts a worker of its own
        self._replies: queue.Queue = queue.Queue()
        threading.Thread(target=self._read_replies, daemon=True).start()
        try:
            ready = self._wait(_START_SECONDS) == b"R"
        except BaseException:                    # Ctrl-C while it starts
            self.kill()
            raise
        if not ready:                            # a broken installation, not a bad script
            self.kill()
            raise RuntimeError(f"the Lua worker ({luaworker.__file__}) did not start")

    def _read_replies(self):
        out = self.proc.stdout
        try:
            self._replies.put(out.read(1))
            while True:
                header = out.read(HEADER.size)
                if len(header) < HEADER.size:
                    break
                size = HEADER.unpack(header)[0]
                if size > 4 * MAX_BYTES + 64 * MAX_ENTRIES:
                    break
                self._replies.put(out.read(size))
        except (OSError, ValueError):
            pass
        self._replies.put(None)

    def _wait(self, seconds: float):
        try:
            return self._replies.get(timeout=seconds)
        except queue.Empty:
            return _TIMEOUT

    def request(self, source: bytes, chunkname: str, limits: dict, seconds: float):
        body = pickle.dumps((source, chunkname, limits), protocol=pickle.HIGHEST_PROTOCOL)
        try:
            self.proc.stdin.write(HEADER.pack(len(body)) + body)
            self.proc.stdin.flush()
        except OSError:
            raise _WorkerFailed("the Lua worker stopped") from None
        reply = self._wait(seconds)
        if reply is _TIMEOUT:
            raise _WorkerFailed(f"time limit exceeded ({seconds:g} s; an endless loop?)")
        if not reply:
            raise _WorkerFailed("the script brought the Lua worker down (too much memory?)")
        try:
            return _ReplyUnpickler(io.BytesIO(reply)).load()
        except Exception:  # noqa: BLE001 - a malformed reply is the worker's failure, whatever it is
            raise _WorkerFailed("the Lua worker sent a malformed reply") from None

    def kill(self):
        try:
            self.proc.kill()
            self.proc.wait()
        except OSError:
            pass
        for pipe in (self.proc.stdin, self.proc.stdout):
            try:
                pipe.close()
            except OSError:
                pass


class _ReplyUnpickler(pickle.Unpickler):
    """Replies hold only plain values and LuaObject placeholders."""

    def find_class(self, module, name):
        if name == "LuaObject" and module in ("__main__", luaworker.__name__):
            return LuaObject
        raise pickle.UnpicklingError(f"unexpected {module}.{name} in a reply")


_lock = threading.Lock()
_worker: _Worker | None = None


def _execute(source: bytes, limits: dict, seconds: float):
    """Run one script in the shared worker (started on first use, replaced after a failure)."""
    global _worker
    with _lock:
        try:
            if _worker is None or _worker.owner != os.getpid() or _worker.proc.poll() is not None:
                _worker = None
                _worker = _Worker()
            return _worker.request(source, CHUNKNAME, limits, seconds)
        except BaseException:                # a timeout, a dead worker, Ctrl-C: start afresh next time
            if _worker is not None:
                _worker.kill()
                _worker = None
            raise


@atexit.register
def _stop_worker() -> None:
    if _worker is not None and _worker.owner == os.getpid():
        _worker.kill()


class Sandbox:
    """Runs one FDL file; call :meth:`run` then read its globals with :meth:`get`."""

    def __init__(self, max_memory: int = MAX_MEMORY, max_instructions: int = MAX_INSTRUCTIONS,
                 max_seconds: float = MAX_SECONDS):
        self._limits = {"memory": max_memory, "instructions": max_instructions, "seconds": max_seconds,
                        "every": _HOOK_EVERY, "depth": MAX_DEPTH, "entries": MAX_ENTRIES, "bytes": MAX_BYTES}
        self._hard_seconds = max_seconds + HARD_SECONDS - MAX_SECONDS
        self._globals: dict = {}

    def run(self, source: str, path: str | os.PathLike) -> None:
        """Execute ``source`` (the text of ``path``); FDLScriptError on any failure."""
        if source.startswith("\x1bLua"):
            raise FDLScriptError("binary (precompiled) Lua chunks are not allowed; give Lua source", path)
        if "\x00" in source:
            raise FDLScriptError("script contains a NUL byte; give Lua source text", path)
        try:
            kind, message, values = _execute(source.encode("utf-8", "surrogatepass"), self._limits,
                                             self._hard_seconds)
        except _WorkerFailed as exc:
            raise FDLScriptError(f"script stopped: {exc}", path) from None
        if kind == "memory":
            raise _memory_error(path, None)
        if kind == "convert":
            raise FDLScriptError(f"the script's values cannot be used: {message}", path)
        if kind != "ok":
            raise _script_error(kind, str(message), path)
        self._globals = values

    def get(self, name: str):
        """A global the script defined, as a plain Python value (None when absent)."""
        return self._globals.get(name)


def _memory_error(path, line) -> FDLScriptError:
    return FDLScriptError(f"script exceeded the memory limit ({MAX_MEMORY // (1024 * 1024)} MB)", path, line)


def _script_error(kind: str, message: str, path) -> FDLScriptError:
    text, line = " ".join(message.split()), None        # one line, whatever the script raised
    prefix = CHUNKNAME[1:] + ":"
    if text.startswith(prefix):                    # "FDL:12: message"
        head, _, rest = text[len(prefix):].partition(":")
        if head.isdigit():
            line, text = int(head) or None, rest.strip()
    if "FDL_LIMIT:" in text:
        reason = text.split("FDL_LIMIT:", 1)[1].strip()
        return FDLScriptError(f"script stopped: {reason} (an endless loop?)", path, line)
    if "not enough memory" in text:
        return _memory_error(path, line)
    if "attempt to call a nil value" in text:
        text += " (os, io, require, dofile and other system functions are not available in FDL)"
    if kind == "syntax":               # the line is enough: never echo text of a file that is not Lua
        text = re.sub(r" near '.*$", "", text)
    if len(text) > 300:
        text = text[:300] + "..."
    label = "syntax error" if kind == "syntax" else "Lua error"
    return FDLScriptError(f"{label}: {text}", path, line)
