"""The contract between a physics model's fixed-step integrator and whatever drives it.

An FMU adapts any :class:`Stepper` (``fmus/runtime/slave_support.py``: ``StepperSlave``): the inputs
and outputs are the vectors of the model's interface table (:mod:`pneumaroll.interface`), in
its order.  :class:`~pneumaroll.stepper.PneumaticStepper` and
:class:`~pneumaroll.truck_stepper.TruckStepper` implement it.
"""
from __future__ import annotations

from typing import Protocol, Sequence, runtime_checkable


@runtime_checkable
class Stepper(Protocol):
    """A model advanced over communication steps with inputs held over each step.

    Attributes
    ----------
    t : float
        Time of the current state [s] (the driver may set it, e.g. onto its own time grid).
    output_levels : tuple of int
        Counts of leading outputs that :meth:`outputs` computes more cheaply than all of them.
    """

    t: float
    output_levels: tuple

    def advance(self, H: float, u: Sequence[float], derivatives=None):
        """Advance by ``H`` with the input vector ``u`` (and, optionally, the inputs' time
        derivatives at the step's start, ``{(input position, order): value}``); raise
        :class:`~pneumaroll.stepper.PhysicsError` (state unchanged) on a bad input or state.
        Returns the outputs at the new state and ``u`` when computing them came for free,
        else None."""

    def inputs_after(self, H: float, u: Sequence[float], derivatives) -> list:
        """The inputs at the end of a step of ``H`` along the polynomial ``derivatives`` give
        them (``u`` itself without derivatives)."""

    def outputs(self, u: Sequence[float], count: int) -> list:
        """The output vector at the current state and inputs ``u``, its first ``count``
        entries valid at least; raises ``PhysicsError`` when the inputs are out of domain."""

    def get_state(self):
        """A plain, JSON-serialisable snapshot of everything that evolves."""

    def set_state(self, state) -> None:
        """Restore a :meth:`get_state` snapshot (after :meth:`check_restorable`)."""

    def check_restorable(self, state) -> None:
        """Raise ``PhysicsError`` naming the value when a :meth:`get_state` document of the
        right form has no physical sense (a mass not positive, a value not finite or beyond
        what the model describes); changes nothing."""

    def snapshot(self):
        """What :meth:`restore` needs to undo a step that failed (cheaper than get_state)."""

    def restore(self, snapshot) -> None:
        """Undo to a :meth:`snapshot`."""
