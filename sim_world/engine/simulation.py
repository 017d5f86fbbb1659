"""One run of the fast engine: set-up, chunked advance with progress, the measures.

>>> from repatt_ros.core.params import load_params
>>> sim = Simulation(load_params(overrides=["world.robots=4", "world.targets=10"]))
>>> result = sim.run()          # RunResult: t90 (None when censored), delivered, ...

T90 is the simulated time (s) at the end of the step in which ``ceil(goal_fraction *
total)`` targets have been deposited (terminated).  A run that has not got there by
``run.time_cap`` is *censored* (truncated): ``t90`` is None and ``censored`` True;
the two are never mixed.  After every chunk the engine checks conservation
(ground + carried + processing + delivered = total).
"""
from __future__ import annotations

from dataclasses import asdict, dataclass, field
import math
import time

import numpy as np

from repatt_ros.core import compile_notice
from repatt_ros.core.extension import is_builtin
from repatt_ros.core.params import Params
from repatt_ros.core.plugins import compile_errors_named
from repatt_ros.core.policy import make_command, make_controller_state, make_observation
from repatt_ros.core.variants import ext_state_for
from sim_world.engine import kernels as engine
from sim_world.rules import band_fractions, run_goal
from sim_world.scenario import build_scenario

CHUNK_SECONDS = 50.0  # s simulated between returns to Python (progress, checks)


class ConservationError(RuntimeError):
    """Targets appeared or vanished: a bug, never a result."""


@dataclass
class RunResult:
    """Outcome of one run (times in simulated seconds unless named wall)."""

    t90: float | None
    censored: bool
    delivered: int
    total_targets: int
    sim_time: float
    wall_time: float
    steps: int
    seed: int
    variant: str
    distribution: str
    comm: str
    queue: int
    world_size: float
    robots: int
    goal_fraction: float
    time_cap: float
    layout: str
    delivered_times: list = field(default_factory=list)   # s, one per deposit event
    delivered_counts: list = field(default_factory=list)  # cumulative delivered after it
    band_edges: list = field(default_factory=list)        # m, with a static source
    band_fractions: list = field(default_factory=list)    # share of robot-time per distance band

    def to_json(self) -> dict:
        return asdict(self)


class Simulation:
    """A fast-engine run of ``params`` with ``seed`` (default ``params.run.seed``)."""

    def __init__(self, params: Params, seed: int | None = None):
        self.params = params
        self.seed = int(params.run.seed if seed is None else seed)
        self.core = params.core()
        self.rng = np.random.default_rng(self.seed)
        self.scenario = build_scenario(params, self.rng, self.seed)
        self.world = engine.make_world(self.scenario, self.core)
        n = self.scenario.n_robots
        self.state = make_controller_state(n, self.core.queue, ext_state_for(params, n, self.seed))
        self.advance = engine.advance_function(self.state.ext)
        self.obs = make_observation(n)
        self.cmd = make_command(n)
        self.total = len(self.scenario.targets)
        # with no targets (the single-robot experiment) there is no goal: the run goes to the
        # time cap (the engine is given a goal beyond every target)
        goal = run_goal(self.total, params.run.goal_fraction)
        self.goal = goal if goal is not None else self.total + 1
        self.cap_steps = int(round(params.run.time_cap / self.core.dt))
        self.wall_time = 0.0
        about = "20 s here, a minute or more on a loaded machine"
        if is_builtin(self.state.ext):
            compile_notice.announce("engine", "the engine's kernels", about)
        else:
            compile_notice.announce_uncached(f"the engine's kernels for variant {params.controller.variant}",
                                             about)
        t0 = time.perf_counter()  # compile (or load from cache) before any step is timed
        with compile_errors_named(self.state.ext):
            self.advance(self.world, self.state, self.obs, self.cmd, self.core, self.rng, 0, self.goal)
        self.compile_time = time.perf_counter() - t0

    # --- state views ---------------------------------------------------------
    @property
    def steps(self) -> int:
        return int(self.world.counters[engine.C_STEP])

    @property
    def time(self) -> float:
        """Return the simulated time, s."""
        return self.steps * self.core.dt

    @property
    def delivered(self) -> int:
        return int(self.world.counters[engine.C_DELIVERED])

    @property
    def done(self) -> bool:
        return self.world.counters[engine.C_GOAL_STEP] >= 0 or self.steps >= self.cap_steps

    def check_conservation(self) -> None:
        w = self.world
        ground = int(w.alive.sum())
        held = int(w.carried.sum() + w.processing.sum())
        if ground != w.counters[engine.C_GROUND] or ground + held + self.delivered != self.total:
            raise ConservationError(
                f"targets not conserved at t={self.time:.3f} s: ground {ground} + carried {held} "
                f"+ delivered {self.delivered} != total {self.total}")

    # --- running -------------------------------------------------------------
    def advance_to(self, t_stop: float) -> None:
        """Advance until simulated time ``t_stop`` (s), the goal or the time cap."""
        stop = min(self.cap_steps, int(round(t_stop / self.core.dt)))
        t0 = time.perf_counter()
        self.advance(self.world, self.state, self.obs, self.cmd, self.core, self.rng, stop, self.goal)
        self.wall_time += time.perf_counter() - t0
        self.check_conservation()

    def run(self, progress=None, stops=()) -> RunResult:
        """Run to the goal or the cap.

        ``progress``: a callable ``(sim)`` called after every chunk (e.g. a tqdm update).
        ``stops``: simulated times (s) at which to return to Python, e.g. for snapshots,
        each given to ``progress`` too.
        """
        marks = sorted({float(t) for t in stops})
        while not self.done:
            nxt = (math.floor(self.time / CHUNK_SECONDS) + 1) * CHUNK_SECONDS
            upcoming = [t for t in marks if t > self.time + 1e-9]
            if upcoming:
                nxt = min(nxt, upcoming[0])
            self.advance_to(nxt)
            if progress is not None:
                progress(self)
        return self.result()

    def result(self) -> RunResult:
        w = self.world
        p = self.params
        goal_step = int(w.counters[engine.C_GOAL_STEP])
        reached = goal_step >= 0
        n_ev = int(w.counters[engine.C_EVENTS])
        return RunResult(
            t90=round(goal_step * self.core.dt, 9) if reached else None, censored=not reached,
            delivered=self.delivered, total_targets=self.total, sim_time=round(self.time, 9),
            wall_time=self.wall_time, steps=self.steps, seed=self.seed,
            variant=p.controller.variant, distribution=p.world.distribution, comm=p.signal.comm,
            queue=p.signal.queue, world_size=p.world.size, robots=p.world.robots,
            goal_fraction=p.run.goal_fraction, time_cap=p.run.time_cap,
            layout=self.scenario.layout_source,
            delivered_times=[round(float(t), 9) for t in w.ev_time[:n_ev]],
            delivered_counts=[int(c) for c in w.ev_delivered[:n_ev]],
            **self._bands(),
        )

    def _bands(self) -> dict:
        w = self.world
        if np.isnan(w.band_source[0]) or self.steps == 0:
            return {}
        robot_time = self.steps * self.core.dt * len(w.px)
        return {"band_edges": [float(e) for e in w.band_edges],
                "band_fractions": band_fractions(w.band_time, robot_time)}
