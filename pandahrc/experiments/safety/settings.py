"""A safety scenario's ``params`` as the filters' parameter objects (Papers IV and V)."""

from __future__ import annotations

from typing import Any

from pandahrc.safety.parameters import BarrierParameters, TankParameters


def barrier_parameters(p: dict[str, Any]) -> BarrierParameters:
    """``gamma``, ``exponent`` (kappa = gamma h^Z), ``safety_distance`` D_s, ``braking_acceleration`` a_br."""
    return BarrierParameters(
        gamma=float(p.get("gamma", 1.0)),
        exponent=int(p.get("exponent", 3)),
        safety_distance=float(p.get("safety_distance", 0.05)),
        braking_acceleration=float(p.get("braking_acceleration", 10.0)),
    )


def tank_parameters(p: dict[str, Any]) -> TankParameters:
    """``params.tank``: T(0), floor delta, ceiling T_bar, alpha fraction, k_C (Paper IV Eqs. 53-64)."""
    return TankParameters(**{k: float(v) for k, v in (p.get("tank") or {}).items()})
