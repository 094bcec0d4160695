"""Design for a target: parametrised robot families and the criteria of a design (issue 25).

A design is a point ``x`` in a family's bounded box (:mod:`itd_pin.design.families`: the
ITD II-type slider hexapod, the Gough–Stewart and the Delta examples); its robot is a
:class:`~itd_pin.model.chain.ClosedChain`. :func:`~itd_pin.design.criteria.evaluate` computes
its criteria against a :class:`~itd_pin.design.criteria.Target` with the toolkit's own
machinery. The top layer (beside ``experiments``): it may import anything below it; only the
CLI imports it.
"""

from itd_pin.design.criteria import OBJECTIVES, Evaluation, Target, evaluate, evaluate_many
from itd_pin.design.families import FAMILIES, family
from itd_pin.design.space import Family, Member, Parameter

__all__ = [
    "FAMILIES",
    "OBJECTIVES",
    "Evaluation",
    "Family",
    "Member",
    "Parameter",
    "Target",
    "evaluate",
    "evaluate_many",
    "family",
]
