"""Benchmark of the "Following Faces" tracker: detector frames/s and frame-to-FAP latency.

Run from the repository root::

    .venv/bin/python bench/tracker.py [--frames 150] [--detect-width 320]

1. Detector throughput on 640×480 frames of a real face photograph moving along the test path
   (scikit-image's astronaut portrait): the tuned settings, and full resolution for comparison.
2. Latency on a live pipeline: a simulated 30 frames/s camera feeds the tracker threads (which
   drop stale frames); each observation goes through the gaze rules into the streaming engine and
   the FAP frame is produced at once. Latency = the frame's arrival (read from the camera) to its
   FAP frame being ready. This excludes the consumer's own tick period (Blender's timer), which
   adds up to one output frame of waiting on top.

Targets on the project's 2-core machine: at least 30 frames/s and at most 30 ms.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import threading
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from fdl_addon.engine.interactive import synthetic  # noqa: E402
from fdl_addon.engine.interactive.gaze import GazePolicy  # noqa: E402
from fdl_addon.engine.interactive.streaming import StreamingEngine  # noqa: E402
from fdl_addon.engine.interactive.tracker import FaceDetector, FaceTracker, Source  # noqa: E402

SIZE = (640, 480)


def path_frames(n: int) -> tuple[list, list]:
    """``n`` frames of the test path (repeated as needed) and whether each shows the face."""
    pairs = [(stage.start is not None, frame) for stage, frame in synthetic.frames(size=SIZE, face_width=160)]
    pairs = (pairs * (n // len(pairs) + 1))[:n]
    return [f for _, f in pairs], [has for has, _ in pairs]


def detector_rate(detector: FaceDetector, frames: list, truth: list) -> tuple[float, str]:
    """Frames per second, and a note of faces found / false detections."""
    detector.largest(frames[0])                 # warm-up
    found = []
    t0 = time.perf_counter()
    for frame in frames:
        found.append(detector.largest(frame) is not None)
    rate = len(frames) / (time.perf_counter() - t0)
    hits = sum(f and t for f, t in zip(found, truth, strict=True))
    false = sum(f and not t for f, t in zip(found, truth, strict=True))
    return rate, f"face found in {hits}/{sum(truth)} frames showing it, {false} false detections"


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


def pipeline_latency(frames: list, fps_in: float, fps_out: float, detector: FaceDetector):
    """Latencies (ms) of every observed frame, and the frames dropped as stale."""
    engine = StreamingEngine(fps=fps_out, seed=1)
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
    tracker = FaceTracker(source, on_observation, detector=detector).start()
    tracker.join(60)
    return latencies, tracker.dropped


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=150)
    parser.add_argument("--detect-width", type=int, default=320)
    args = parser.parse_args(argv)

    frames, truth = path_frames(args.frames)
    tuned = FaceDetector(detect_width=args.detect_width)
    rate, note = detector_rate(tuned, frames, truth)
    print(f"detector, {SIZE[0]}x{SIZE[1]} frames, detect width {args.detect_width}, scaleFactor "
          f"{tuned.scale_factor}, minNeighbors {tuned.min_neighbors}, minSize {tuned.min_size}: "
          f"{rate:.1f} frames/s ({note})")
    few = max(10, args.frames // 3)
    full_rate, full_note = detector_rate(FaceDetector(scale_factor=1.1, min_neighbors=5, detect_width=0),
                                         frames[:few], truth[:few])
    print(f"detector, full resolution, scaleFactor 1.1, minNeighbors 5 (OpenCV defaults): "
          f"{full_rate:.1f} frames/s ({full_note})")

    latencies, dropped = pipeline_latency(frames, 30.0, 25.0, tuned)
    latencies.sort()
    p95 = latencies[int(0.95 * (len(latencies) - 1))]
    print(f"latency, 30 frames/s camera -> FAP frame at 25 fps, {len(latencies)} frames observed, "
          f"{dropped} dropped as stale: median {statistics.median(latencies):.1f} ms, "
          f"95th percentile {p95:.1f} ms, max {latencies[-1]:.1f} ms")
    ok = rate >= 30.0 and statistics.median(latencies) <= 30.0
    print("targets (>= 30 frames/s, <= 30 ms median latency):", "met" if ok else "NOT met")
    return 0


if __name__ == "__main__":
    sys.exit(main())
