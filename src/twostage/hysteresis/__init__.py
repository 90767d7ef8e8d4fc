"""Input-side hysteresis operators, the stack's creep, and the factories that build them."""

from __future__ import annotations

from ..params import RigParams
from .base import Hysteresis, NoHysteresis
from .bouc_wen import BoucWen
from .creep import Creep
from .prandtl_ishlinskii import PrandtlIshlinskii
from .preisach import Preisach


def make_hysteresis(rig: RigParams) -> Hysteresis:
    """The operator named by ``rig.hysteresis.model``, in its initial state (a rate-dependent
    operator measures rates between the plant's substep points)."""
    h, p = rig.hysteresis, rig.piezo
    if h.model == "bouc-wen":
        bw = h.bouc_wen
        return BoucWen(alpha=bw.alpha, b=bw.b, g=bw.g, u_min=p.u_min, u_max=p.u_max,
                       normalise=bw.normalise)
    if h.model == "prandtl-ishlinskii":
        pi = h.prandtl_ishlinskii
        return PrandtlIshlinskii(n_plays=pi.n_plays, r_max=pi.r_max, decay=pi.decay,
                                 u_min=p.u_min, u_max=p.u_max, normalise=pi.normalise,
                                 rate_coefficient=pi.rate_coefficient,
                                 spacing=rig.controller.dt / rig.simulation.substeps)
    if h.model == "preisach":
        pr = h.preisach
        return Preisach(n_levels=pr.n_levels, share=pr.share, width=pr.width,
                        u_min=p.u_min, u_max=p.u_max)
    return NoHysteresis()


def make_creep(rig: RigParams) -> Creep | None:
    """The stack's creep operator on the plant's substep grid, or None without creep."""
    c = rig.hysteresis.creep
    if c.gamma == 0.0:
        return None
    return Creep(gamma=c.gamma, tau_min=c.tau_min, decades=c.decades,
                 spacing=rig.controller.dt / rig.simulation.substeps)


__all__ = ["BoucWen", "Creep", "Hysteresis", "NoHysteresis", "PrandtlIshlinskii", "Preisach",
           "make_creep", "make_hysteresis"]
