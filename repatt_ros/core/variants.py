"""The algorithm variants (flags of the paper's Algorithm 1) and the communication models.

SPEC section 3.  :data:`VARIANTS` is the one registry of the algorithms: a name maps to a
:class:`Variant` (the behaviour flags, the controller options the variant forces, a one-line
description).  The schema's ``controller.variant`` choices, the command lines' ``--variant``
choices, README's ``--variant`` row and the reports' algorithm order all read it, in its
order.  A variant made of existing behaviours is one new entry (:func:`register_variant`
at run time):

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

from dataclasses import dataclass
import math
from typing import Any, Callable, NamedTuple

from repatt_ros.core.extension import Extension, ExtState, make_ext_state, register_extension


class VariantFlags(NamedTuple):
    repel: bool      # searching robots listen to repulsion (and broadcast it while searching)
    attract: bool    # searching robots listen to attraction; acquiring robots seeing > c_m broadcast it
    repeller: bool   # every robot broadcasts repulsion in every state


@dataclass(frozen=True)
class Variant:
    """One algorithm: its behaviour flags, the controller options it forces, what it is.

    ``overrides`` are ``(controller parameter, value)`` pairs that replace the run's value
    of that ``controller.*`` parameter whenever this variant runs (e.g. the Global
    Detector's infinite view range).  ``extension``: behaviour of its own (a state and
    decision hooks, :class:`repatt_ros.core.extension.Extension`), whose options are the
    params section ``section``; None for a variant made of the flags alone.
    """

    flags: VariantFlags
    description: str
    overrides: tuple[tuple[str, Any], ...] = ()
    extension: Extension | None = None
    section: str | None = None


#: The registry: variant name -> behaviour, in the order the reports list the algorithms.
VARIANTS: dict[str, Variant] = {
    "random_walk": Variant(VariantFlags(False, False, False), "random walk, no signals"),
    "repeller": Variant(VariantFlags(True, False, True),
                        "every robot broadcasts repulsion in every state, searchers avoid it"),
    "selective_repulsion": Variant(VariantFlags(True, False, False),
                                   "searching robots broadcast and avoid repulsion"),
    "selective_attraction": Variant(VariantFlags(False, True, False),
                                    "robots seeing over c_m targets call searching robots"),
    "rep_att": Variant(VariantFlags(True, True, False), "selective repulsion and selective attraction"),
    "global_detector": Variant(VariantFlags(False, False, False),
                               "random walk with an infinite view range",
                               overrides=(("view_range", math.inf),)),
}

#: comm name -> (amplitude model, multiplicative noise of eq 5 on?)
COMM_MODELS: dict[str, tuple[str, bool]] = {
    "ideal": ("linear", False),        # eq 1
    "sound": ("sound", False),         # eq 4
    "noisy_sound": ("sound", True),    # eq 4 with eq 5
}

#: called with no argument after the registry changed (the schema refreshes its choices)
_LISTENERS: list[Callable[[], None]] = []


def on_registry_change(listener: Callable[[], None]) -> None:
    """Call ``listener()`` whenever :func:`register_variant` or :func:`unregister_variant` ran."""
    _LISTENERS.append(listener)


def register_variant(name: str, variant: Variant) -> None:
    """Add (or replace) the variant ``name``: the schema, parsers and reports accept it from now on."""
    if not isinstance(variant, Variant):
        raise TypeError(f"variant {name!r}: expected a Variant, got {type(variant).__name__}")
    if variant.extension is not None:
        register_extension(variant.extension)
    VARIANTS[name] = variant
    for listener in _LISTENERS:
        listener()


def unregister_variant(name: str) -> None:
    """Remove the variant ``name`` (a test's temporary entry); KeyError when there is none."""
    get_variant(name)
    del VARIANTS[name]
    for listener in _LISTENERS:
        listener()


def get_variant(name: str) -> Variant:
    """Return the registry entry of a variant; KeyError names the allowed variants."""
    try:
        return VARIANTS[name]
    except KeyError:
        raise KeyError(f"unknown variant {name!r}; expected one of {', '.join(VARIANTS)}") from None


def variant_flags(name: str) -> VariantFlags:
    """Return the flags of a variant; KeyError names the allowed variants."""
    return get_variant(name).flags


def variant_overrides(name: str) -> dict[str, Any]:
    """Return the controller parameters the variant forces (name -> value)."""
    return dict(get_variant(name).overrides)


def ext_state_for(params, n: int, seed) -> ExtState:
    """Return the ``ext`` of ``n`` robots of ``params``' variant (NO_EXTENSION for a built-in).

    ``params``: :class:`repatt_ros.core.params.Params`; ``seed``: the run's seed, or a robot's
    ``[seed, robot_id]`` (each robot its own plugin stream, as its controller stream).
    """
    name = params.controller.variant
    v = get_variant(name)
    options = params.as_dict().get(v.section, {}) if v.section else {}
    return make_ext_state(v.extension, name, n, options, seed)


def variants_readme_row() -> str:
    """Return README's ``--variant`` table row, generated from the registry."""
    return "| `--variant` | " + ", ".join(f"`{n}`" for n in VARIANTS) + " |"
