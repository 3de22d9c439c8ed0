"""Running MPC re-solves off the 1 kHz control path.

:class:`SolverWorker` owns one :class:`~pandahrc.stiction.mpc.TrajectoryMPC` in a daemon
thread. ``submit`` never blocks (a newer request replaces one not yet started); ``poll``
returns finished solutions without blocking. The control callback therefore only copies a
few arrays; the solve itself (a few ms) runs concurrently. :class:`InlineSolver` has the same
interface and solves at ``submit`` time (offline scenarios: deterministic, and timed).
"""

from __future__ import annotations

import threading
from collections import deque

from pandahrc.stiction.mpc import MpcSettings, MpcSolution, SolveRequest, TrajectoryMPC


class InlineSolver:
    """Solve at once (offline lockstep loops)."""

    def __init__(self, settings: MpcSettings | None = None) -> None:
        self.mpc = TrajectoryMPC(settings)
        self._done: deque[MpcSolution] = deque()

    def submit(self, request: SolveRequest) -> None:
        try:
            self._done.append(self.mpc.solve(request))
        except ValueError as exc:  # invalid request: report as a failed solve
            self._done.append(MpcSolution(request, None, f"refused: {exc}", 0.0, 0, float("inf")))

    def poll(self) -> list[MpcSolution]:
        out = list(self._done)
        self._done.clear()
        return out

    def close(self) -> None:
        pass


class SolverWorker:
    """One background thread with a one-slot request mailbox."""

    def __init__(self, settings: MpcSettings | None = None) -> None:
        self.mpc = TrajectoryMPC(settings)
        self._cv = threading.Condition()
        self._request: SolveRequest | None = None
        self._done: deque[MpcSolution] = deque()
        self._stop = False
        self.replaced = 0  # requests overwritten before they started
        self.errors: list[str] = []
        self._thread = threading.Thread(target=self._run, name="mpc-solver", daemon=True)
        self._thread.start()

    def submit(self, request: SolveRequest) -> None:
        with self._cv:
            if self._request is not None:
                self.replaced += 1
            self._request = request
            self._cv.notify()

    def poll(self) -> list[MpcSolution]:
        with self._cv:
            out = list(self._done)
            self._done.clear()
        return out

    def busy(self) -> bool:
        with self._cv:
            return self._request is not None

    def close(self) -> None:
        with self._cv:
            self._stop = True
            self._cv.notify()
        self._thread.join(timeout=2.0)

    def _run(self) -> None:
        while True:
            with self._cv:
                while self._request is None and not self._stop:
                    self._cv.wait()
                if self._stop:
                    return
                request = self._request
            assert request is not None
            try:
                solution = self.mpc.solve(request)
            except ValueError as exc:  # invalid request: report as a failed solve
                self.errors.append(str(exc))
                solution = MpcSolution(request, None, f"refused: {exc}", 0.0, 0, float("inf"))
            with self._cv:
                if self._request is request:
                    self._request = None
                self._done.append(solution)
