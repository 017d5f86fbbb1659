"""The algorithm variants (flags of the paper's Algorithm 1) and the communication models.

SPEC section 3:

======================  =====  =======  ========
variant                 repel  attract  repeller
======================  =====  =======  ========
random_walk             no     no       no
repeller                yes    no       yes
selective_repulsion     yes    no       no
selective_attraction    no     yes      no
rep_att                 yes    yes      no
global_detector         no     no       no      (Random Walk with V_r = infinity)
======================  =====  =======  ========
"""
from __future__ import annotations

from typing import NamedTuple


class VariantFlags(NamedTuple):
    repel: bool      # searching robots listen to repulsion (and broadcast it while searching)
    attract: bool    # searching robots listen to attraction; acquiring robots seeing > c_m broadcast it
    repeller: bool   # every robot broadcasts repulsion in every state


VARIANTS: dict[str, VariantFlags] = {
    "random_walk": VariantFlags(False, False, False),
    "repeller": VariantFlags(True, False, True),
    "selective_repulsion": VariantFlags(True, False, False),
    "selective_attraction": VariantFlags(False, True, False),
    "rep_att": VariantFlags(True, True, False),
    "global_detector": VariantFlags(False, False, False),
}

#: comm name -> (amplitude model, multiplicative noise of eq 5 on?)
COMM_MODELS: dict[str, tuple[str, bool]] = {
    "ideal": ("linear", False),        # eq 1
    "sound": ("sound", False),         # eq 4
    "noisy_sound": ("sound", True),    # eq 4 with eq 5
}


def variant_flags(name: str) -> VariantFlags:
    """Return the flags of a variant; KeyError names the allowed variants."""
    try:
        return VARIANTS[name]
    except KeyError:
        raise KeyError(f"unknown variant {name!r}; expected one of {', '.join(VARIANTS)}") from None
