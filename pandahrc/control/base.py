"""The interface every control law implements (after ros2_control's controller interface).

Lifecycle: construct (allocate, may be slow) -> :meth:`ControlLaw.reset` (on activation,
real-time safe) -> :meth:`ControlLaw.compute` once per 1 ms cycle (real-time safe: no
solver creation, no I/O, no logging). Parameters are validated before they reach a law; a
law may still raise :class:`ValueError` for inputs it cannot handle, and the node then
refuses the input and sends nothing.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import Generic, TypeVar

Inputs = TypeVar("Inputs")
Outputs = TypeVar("Outputs")


class ControlLaw(ABC, Generic[Inputs, Outputs]):
    """A pure ``compute(inputs) -> outputs`` law with explicit reset."""

    @abstractmethod
    def reset(self, inputs: Inputs) -> None:
        """Re-initialise internal state from the current measurement (real-time safe)."""

    @abstractmethod
    def compute(self, inputs: Inputs) -> Outputs:
        """One control cycle (real-time safe)."""
