"""The integer codes the jitted kernels switch on, defined once.

Each string option of ``config/params.yaml`` that changes what the compiled code does
is seen by the kernels as an integer: :meth:`repatt_ros.core.params.Params.core`
turns the name into its code through the tables below, and the kernels
(:mod:`repatt_ros.core.policy`, :mod:`repatt_ros.core.signals`,
:mod:`repatt_ros.core.gradient_filter`) compare against the module-level constants,
which numba reads as compile-time constants.  The tables are built from the
constants, so a name and the branch it selects cannot drift apart.

The controller states (``ControllerState.mode``, ``Command.state``) are coded here too,
with their names indexed by code (:data:`STATE_NAMES`).
"""
from __future__ import annotations

# controller.combine: how attraction and repulsion factors of Algorithm 1 combine
COMBINE_OVERRIDE = 0    # a non-zero attraction gradient overrides repulsion
COMBINE_MULTIPLY = 1    # the factors compose

# controller.homing_rule: when a robot with a partial load goes home
HOMING_FULL = 0                  # only with a full load (c_m)
HOMING_FULL_OR_EMPTY_VIEW = 1    # also right after a pick-up that leaves no target in view
HOMING_FULL_OR_TIMEOUT = 2       # also after homing_timeout s searching with nothing in view

# signal.filter: the averaging filter's queues
FILTER_BLOCK = 0     # non-overlapping queues
FILTER_SLIDING = 1   # the last Q readings at every step
FILTER_ADJACENT = 2  # every step the last Q readings against the Q before them

# signal.filter_restart: when the filter's queues restart
RESTART_SEARCH = 0   # each time a robot enters searching
RESTART_TURN = 1     # also when each random turn ends

# signal.noise_kind: how the 0.06 of eq 5 (signal.noise_std) is read
NOISE_STD = 0        # 1 - N(0, noise_std): a standard deviation
NOISE_BOUND = 1      # 1 - U(-noise_std, noise_std): a bound

# controller.homing_avoidance: what a homing robot does on a bump
HOMING_STRAIGHT = 0  # the paper's: avoid it as in any state (AVOIDING), then straight to the nest again
HOMING_FOLLOW = 1    # Bug-style: follow the obstacle until the nest bearing is free again

# controller.avoid_turn: the escape heading after a bump
AVOID_NORMAL = 0     # the obstacle's outward normal + U(-avoid_spread, avoid_spread)
AVOID_RANDOM = 1     # a random turn: heading + N(turn_mean, turn_std)

# the amplitude model of signal.comm (repatt_ros.core.variants.COMM_MODELS)
SIGNAL_LINEAR = 0    # eq 1
SIGNAL_SOUND = 1     # eq 4

# signal.sound_model: how sound sources add up
SOUND_LITERAL = 0    # ambient per source, cut at c_max, noise per source
SOUND_PHYSICAL = 1   # ambient once, no cut-off, noise on the total

# signal types: the index k of intensities and speakers (world.source_signal names them)
REPULSION = 0
ATTRACTION = 1

# controller states (SPEC section 2)
SEARCHING = 0
ACQUIRING = 1
HOMING = 2
AVOIDING = 3

#: option name -> code, per option (the allowed names of the schema, in this order)
COMBINE_CODES = {"override": COMBINE_OVERRIDE, "multiply": COMBINE_MULTIPLY}
HOMING_CODES = {"full": HOMING_FULL, "full_or_empty_view": HOMING_FULL_OR_EMPTY_VIEW,
                "full_or_timeout": HOMING_FULL_OR_TIMEOUT}
FILTER_CODES = {"block": FILTER_BLOCK, "sliding": FILTER_SLIDING, "adjacent": FILTER_ADJACENT}
RESTART_CODES = {"search": RESTART_SEARCH, "search_and_turn": RESTART_TURN}
NOISE_CODES = {"std": NOISE_STD, "bound": NOISE_BOUND}
AVOID_CODES = {"normal": AVOID_NORMAL, "random_turn": AVOID_RANDOM}
HOMING_AVOIDANCE_CODES = {"straight": HOMING_STRAIGHT, "follow": HOMING_FOLLOW}
SIGNAL_MODEL_CODES = {"linear": SIGNAL_LINEAR, "sound": SIGNAL_SOUND}
SOUND_MODEL_CODES = {"literal": SOUND_LITERAL, "physical": SOUND_PHYSICAL}
SIGNAL_TYPE_CODES = {"repulsion": REPULSION, "attraction": ATTRACTION}
STATE_CODES = {"searching": SEARCHING, "acquiring": ACQUIRING, "homing": HOMING,
               "avoiding": AVOIDING}
#: state names, indexed by the state code: ("searching", "acquiring", "homing", "avoiding")
STATE_NAMES = tuple(sorted(STATE_CODES, key=STATE_CODES.__getitem__))
