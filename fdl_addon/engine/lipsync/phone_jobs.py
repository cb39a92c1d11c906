"""The phone-pass jobs of a long recording (:mod:`.phone_worker`), run beside its word passes.

The word passes run in this process, one block after another. Each job goes to a worker process as
soon as it is made, at most ``AHEAD`` at a time, so that the rest can still be taken back: once the
word passes are done, this process runs the jobs not yet sent itself, from the last backwards,
while the worker goes on from the first. A job gives the same phones wherever it runs, so the result
never depends on how the work was shared, on the number of cores or on whether the worker could
start at all (then every job runs here).

One worker serves one recording; it is started with the first job and stopped by :meth:`close`
(also when the alignment fails or is interrupted). It reads only its standard input, so it also
ends when this process does.
"""

from __future__ import annotations

import os
import pickle
import subprocess
import sys
import threading

from . import phone_worker
from .phone_worker import HEADER, run_job

AHEAD = 2                     # jobs sent to the worker and not yet answered, at most


class PhoneJobs:
    """``add(job)`` -> its number; ``results()`` -> the rows of every job, in order."""

    def __init__(self, settings: list[dict]):
        self._settings = settings
        self._jobs: list = []
        self._rows: dict[int, list | None] = {}
        self._sent = 0                      # jobs [0, sent) went to the worker
        self._kept = None                   # jobs [kept, ...) are this process's (once results() runs)
        self._waiting = 0                   # sent and not yet answered
        self._lock = threading.Condition()
        self._proc = None
        self._alive = False

    def add(self, job) -> int:
        with self._lock:
            self._jobs.append(job)
            if self._proc is None:
                self._start()
            self._lock.notify_all()
        return len(self._jobs) - 1

    def results(self) -> list:
        with self._lock:
            self._kept = len(self._jobs)
            self._lock.notify_all()
        while True:
            with self._lock:
                while self._alive and self._waiting and self._sent >= self._kept:
                    self._lock.wait()
                if self._sent >= self._kept:
                    break
                self._kept -= 1
                number = self._kept
            rows = run_job(self._settings, self._jobs[number])
            with self._lock:
                self._rows[number] = rows
        self.close()
        for number in range(len(self._jobs)):      # what a worker that died did not answer
            if number not in self._rows:
                self._rows[number] = run_job(self._settings, self._jobs[number])
        return [self._rows[number] for number in range(len(self._jobs))]

    def close(self) -> None:
        with self._lock:
            self._alive = False
            self._lock.notify_all()
            proc, self._proc = self._proc, self._proc or False
        if proc:
            proc.kill()
            proc.wait()
            for pipe in (proc.stdin, proc.stdout):
                pipe.close()

    def _start(self) -> None:
        # No site import (-S) for a fast start: PocketSphinx comes through PYTHONPATH.
        env = dict(os.environ, PYTHONPATH=os.pathsep.join(p for p in sys.path if p))
        try:
            self._proc = subprocess.Popen([sys.executable, "-S", phone_worker.__file__], stdin=subprocess.PIPE,
                                          stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, env=env)
        except OSError:                            # no worker: every job runs here
            self._proc = False
            return
        self._alive = True
        threading.Thread(target=self._send, args=(self._proc,), daemon=True).start()
        threading.Thread(target=self._receive, args=(self._proc,), daemon=True).start()

    def _send(self, proc) -> None:
        try:
            _write(proc.stdin, self._settings)
            while True:
                with self._lock:
                    while self._alive and (self._waiting >= AHEAD or self._sent >= self._limit()):
                        self._lock.wait()
                    if not self._alive:
                        return
                    number = self._sent
                    self._sent += 1
                    self._waiting += 1
                _write(proc.stdin, (number, self._jobs[number]))
        except (OSError, ValueError):
            self._stop()

    def _receive(self, proc) -> None:
        try:
            while (header := proc.stdout.read(HEADER.size)) and len(header) == HEADER.size:
                number, rows = pickle.loads(proc.stdout.read(HEADER.unpack(header)[0]))
                with self._lock:
                    self._rows[number] = rows
                    self._waiting -= 1
                    self._lock.notify_all()
        except (OSError, ValueError, pickle.UnpicklingError, EOFError):
            pass
        self._stop()

    def _limit(self) -> int:
        return len(self._jobs) if self._kept is None else self._kept

    def _stop(self) -> None:
        with self._lock:
            self._alive = False
            self._lock.notify_all()


def _write(stream, message) -> None:
    body = pickle.dumps(message, protocol=pickle.HIGHEST_PROTOCOL)
    stream.write(HEADER.pack(len(body)) + body)
    stream.flush()
