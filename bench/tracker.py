"""Benchmark of "Following Faces" on real footage: detection, following, ``pursuit`` on 1080p, webcam.

Run from the repository root::

    .venv/bin/python bench/tracker.py [--seconds 10] [--webcam-frames 600] [--previous REV]

Every figure is printed for this version beside the previous one, measured in the same run: the
previous version is the commit before YuNet came in (or ``--previous REV``), taken out of git into a
temporary folder and run in its own process with its defaults (Viola–Jones on frames scaled to
320 px, every frame scanned, no target tracking), exactly as the same measurement of this version.

1. Detection on the labelled frames of the real test videos (``tests/data/video/``, CC BY 2.0):
   faces found of those a person sees (hand-checked boxes), false boxes, ms per 640×480 frame.
2. Following on the hikers video: of the labelled frames showing a face of at least 4 % of the
   width, how many have the eyes following a face 0.2 s later; and in how many frames the eyes
   point to the target's side 0.2 s later (the tests assert at least 95 % of both).
3. ``pursuit`` on 1080p: the hikers video scaled up 3× and cropped to 1920×1080 (no public 1080p
   clip with faces was at hand; the decoder and detector see a real 1080p frame size), written as
   MPEG-4 to a temporary file. Real-time factor = video duration / processing time (≥ 1 keeps up).
4. The webcam path: a simulated 60 frames/s camera at 640×480 (real frames of both videos) feeds the
   tracker threads, which drop stale frames; each observation goes through the gaze rules into the
   streaming engine and the FAP frame is produced at once. Frames/s = frames turned into FAP frames
   per second; latency = the frame's arrival (read from the camera) to its FAP frame being ready.
   Targets: ≥ 60 frames/s and a 95th percentile ≤ 20 ms.

Other processes on the machine show in every figure (the load average is printed); compare the
lines of one run, and the CPU figures (all threads of the process), which load changes least.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
FIGURES = "FIGURES "                    # the prefix of a worker's result line


def previous_revision() -> str:
    """The parent of the commit that added the YuNet detector."""
    added = subprocess.run(["git", "log", "--diff-filter=A", "--format=%H", "--",
                            "fdl_addon/engine/interactive/detectors.py"],
                           cwd=REPO, capture_output=True, text=True, check=True).stdout.split()
    return f"{added[-1]}~1"


def hd_video(folder: Path, seconds: float) -> tuple[str, float]:
    """The hikers video as 1920×1080 MPEG-4; its path and duration."""
    import cv2

    capture = cv2.VideoCapture(str(REPO / "tests" / "data" / "video" / "video_02.mp4"))
    fps = capture.get(cv2.CAP_PROP_FPS)
    path = str(folder / "hikers_1080p.mp4")
    writer = cv2.VideoWriter(path, cv2.VideoWriter_fourcc(*"mp4v"), fps, (1920, 1080))
    n = 0
    while n < seconds * fps:
        ok, frame = capture.read()
        if not ok:
            break
        big = cv2.resize(frame, (1920, 1440), interpolation=cv2.INTER_CUBIC)
        writer.write(big[120:1200])
        n += 1
    writer.release()
    capture.release()
    return path, n / fps


# -- the measurements (run in a worker process, against whichever fdl_addon it imports) -------------
def default_detector():
    """The version's default detector: ``make_detector()`` now, ``FaceDetector()`` before."""
    from fdl_addon.engine.interactive import tracker

    if hasattr(tracker, "FaceDetector"):
        return tracker.FaceDetector()
    from fdl_addon.engine.interactive.detectors import make_detector

    return make_detector()


def detection(detector) -> dict:
    from footage import read_frames, score_detector

    frames = read_frames("video_01.mp4", 30)
    score = score_detector(detector)
    detector.faces(frames[0])
    t0 = time.perf_counter()
    for frame in frames:
        detector.faces(frame)
    return {"score": str(score), "ms": (time.perf_counter() - t0) * 1e3 / len(frames)}


def following() -> dict:
    from footage import VIDEO_DIR, follow, followed, sign_agreement

    seen, stream = follow(str(VIDEO_DIR / "video_02.mp4"))
    hits, checks = followed(seen, "video_02.mp4")
    agree, total = sign_agreement(seen, stream)
    return {"followed": f"{hits}/{checks}", "agree": f"{agree}/{total} ({agree / max(1, total):.1%})"}


def pursuit_hd(path: str, duration: float) -> dict:
    from fdl_addon.engine.interactive.session import pursuit_video

    t0, cpu0 = time.perf_counter(), time.process_time()
    stream = pursuit_video(path, 25.0)
    spent, cpu = time.perf_counter() - t0, time.process_time() - cpu0
    return {"duration": duration, "spent": spent, "cpu": cpu, "frames": stream.n_frames}


class PacedCamera:
    """A stand-in for ``cv2.VideoCapture`` on a camera: frames at a fixed rate, in real time."""

    def __init__(self, frames: list, fps: float):
        self.frames, self.period, self.i = frames, 1.0 / fps, 0
        self.next_time = time.perf_counter()

    def read(self):
        if self.i >= len(self.frames):
            return False, None
        delay = self.next_time - time.perf_counter()
        if delay > 0:
            time.sleep(delay)
        self.next_time += self.period
        frame, self.i = self.frames[self.i], self.i + 1
        return True, frame

    def release(self):
        pass


def webcam(n: int, fps_in: float = 60.0) -> dict:
    from footage import read_frames

    from fdl_addon.engine.interactive.gaze import GazePolicy
    from fdl_addon.engine.interactive.streaming import StreamingEngine
    from fdl_addon.engine.interactive.tracker import FaceTracker, Source

    frames = read_frames("video_01.mp4") + read_frames("video_02.mp4", 240)
    frames = (frames * (n // len(frames) + 1))[:n]
    engine = StreamingEngine(fps=25.0, seed=1)
    policy = GazePolicy(head=True)
    latencies: list[float] = []
    lock = threading.Lock()

    def on_observation(obs):
        for action in policy.update(obs):
            engine.submit(action)
        # This callback doubles as the (single) consumer: the newest FAP frame, right now.
        with lock:
            engine.tick()
        latencies.append((time.perf_counter() - obs.arrival) * 1000.0)

    source = Source(PacedCamera(frames, fps_in), live=True, fps=fps_in, name="paced camera")
    t0, cpu0 = time.perf_counter(), time.process_time()
    tracker = FaceTracker(source, on_observation).start()
    tracker.join(120)
    rate = len(latencies) / (time.perf_counter() - t0)
    cpu_ms = (time.process_time() - cpu0) * 1e3 / max(1, len(latencies))
    latencies.sort()
    return {"rate": rate, "dropped": tracker.dropped, "median": statistics.median(latencies),
            "p95": latencies[int(0.95 * (len(latencies) - 1))], "max": latencies[-1], "cpu_ms": cpu_ms}


def worker(args) -> int:
    sys.path.insert(0, str(REPO / "tests"))          # footage: the test videos and their measures
    import cv2

    figures = {"opencv": cv2.__version__}
    figures["detection"] = detection(default_detector())
    try:
        from fdl_addon.engine.interactive.detectors import HaarDetector

        figures["haar option"] = detection(HaarDetector())
    except ImportError:                              # the previous version has no detector choice
        pass
    figures["following"] = following()
    figures["pursuit"] = pursuit_hd(args.hd, args.hd_seconds)
    figures["webcam"] = webcam(args.webcam_frames)
    print(FIGURES + json.dumps(figures))
    return 0


# -- the report ------------------------------------------------------------------------------------
def run_version(name: str, root: Path, args, hd: str, duration: float) -> dict:
    env = dict(os.environ, PYTHONPATH=str(root))
    cmd = [sys.executable, str(Path(__file__).resolve()), "--worker", "--hd", hd, "--hd-seconds", str(duration),
           "--webcam-frames", str(args.webcam_frames)]
    done = subprocess.run(cmd, env=env, cwd=root, capture_output=True, text=True, timeout=1800)
    lines = [ln for ln in done.stdout.splitlines() if ln.startswith(FIGURES)]
    if done.returncode or not lines:
        raise SystemExit(f"the {name} version failed: {done.stderr.strip().splitlines()[-1:]}")
    return json.loads(lines[-1][len(FIGURES):])


def report(results: dict) -> None:
    print("1. detection on the labelled frames of the real test videos (640x480, the default detector):")
    for name, r in results.items():
        print(f"  {name:9s} {r['detection']['score']}; {r['detection']['ms']:.1f} ms per frame")
        if "haar option" in r:
            haar = r["haar option"]
            print(f"  {name:9s} --detector haar: {haar['score']}; {haar['ms']:.1f} ms per frame")
    print("2. following on the hikers video (real footage, several people):")
    for name, r in results.items():
        f = r["following"]
        print(f"  {name:9s} a face followed 0.2 s after {f['followed']} labelled frames showing one of >= 4 % "
              f"width; the eyes on the target's side 0.2 s later in {f['agree']} frames")
    print("3. pursuit on 1080p video (real-time factor, >= 1 keeps up):")
    for name, r in results.items():
        p = r["pursuit"]
        print(f"  {name:9s} {p['duration']:.1f} s of 1920x1080 video in {p['spent']:.1f} s: "
              f"{p['duration'] / p['spent']:.2f}x real time ({p['frames']} FAP frames); CPU {p['cpu']:.1f} s, "
              f"{p['cpu'] / p['duration']:.2f} cores at real time")
    print("4. webcam path, 640x480 at 60 frames/s (targets >= 60 frames/s, p95 <= 20 ms):")
    for name, r in results.items():
        w = r["webcam"]
        ok = w["rate"] >= 58.0 and w["p95"] <= 20.0          # 58: the paced camera's own rounding
        print(f"  {name:9s} {w['rate']:.1f} frames/s ({w['dropped']} dropped as stale), latency median "
              f"{w['median']:.1f} ms, p95 {w['p95']:.1f} ms, max {w['max']:.1f} ms; CPU {w['cpu_ms']:.1f} ms "
              f"per frame - targets {'met' if ok else 'NOT met'}")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=10.0, help="seconds of 1080p video (default 10)")
    parser.add_argument("--webcam-frames", type=int, default=600, help="frames of the webcam run (default 600)")
    parser.add_argument("--previous", help="git revision of the previous version (default: before YuNet)")
    parser.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    parser.add_argument("--hd", help=argparse.SUPPRESS)
    parser.add_argument("--hd-seconds", type=float, help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.worker:
        return worker(args)
    revision = args.previous or previous_revision()
    print(f"{os.cpu_count()} cores, load average {os.getloadavg()[0]:.1f} (other processes share the cores); "
          f"previous version: {revision}")
    with tempfile.TemporaryDirectory() as tmp:
        old = Path(tmp) / "previous"
        old.mkdir()
        archive = subprocess.run(["git", "archive", revision, "fdl_addon"], cwd=REPO, capture_output=True, check=True)
        subprocess.run(["tar", "-x", "-C", str(old)], input=archive.stdout, check=True)
        hd, duration = hd_video(Path(tmp), args.seconds)
        results = {"previous": run_version("previous", old, args, hd, duration),
                   "new": run_version("new", REPO, args, hd, duration)}
    report(results)
    print(f"load average at the end {os.getloadavg()[0]:.1f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
