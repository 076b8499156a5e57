"""``casadi``'s transcription as a linear program, solved by CasADi's interior-point QP solver ``ipqp``.

The same LP as ``casadi`` (Ipopt) and ``casadi-highs`` (:mod:`toppbench.methods.casadi.highs`),
handed to ``casadi.conic(..., "ipqp")``: a primal-dual interior point on the sparse KKT system,
without Ipopt's NLP machinery (filter line search, restoration, NLP callbacks); 16 iterations
on the UR5 path at N = 1000.

ipqp stops on per-constraint tolerances of complementarity, so its objective error grows
with the number of rows times its final barrier parameter: unscaled (largest cost coefficient
~h = 1e-3), it stopped 1.7e-5 short of HiGHS's optimum on that path (duration off by 1.2e-5).
The objective is therefore scaled to a largest coefficient of 100 (a positive scaling leaves
the optimum unchanged): then it agrees with HiGHS to 1e-9 in duration.

ipqp is not robust on these LPs: on some (e.g. a random planar_2r path at N = 100, or the
``quadratic`` scheme with its equality rows) its LDL factorization meets zero pivots and it runs
out of iterations. Then HiGHS solves the same LP (``details["fallback"]``), its CPU counted
in the solve. With viscous friction the method answers ``unsupported``, as ``casadi-highs``.
"""

from __future__ import annotations

from toppbench.methods.base import register
from toppbench.methods.casadi.highs import IPQP_STATUS, LpMethod


@register("casadi-ipqp")
class CasadiIpqpMethod(LpMethod):
    """``casadi``'s second-order transcription as a linear program, solved by CasADi's ipqp."""

    name = "casadi-ipqp"
    solver = "ipqp"
    label = "ipqp"
    statuses = IPQP_STATUS
    cost_scale = 100.0
    fallback = "highs"
