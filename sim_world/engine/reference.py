"""A slow, obviously-correct reference world: plain Python loops, no grid, no JIT of its own.

It implements the same world as :mod:`sim_world.engine.kernels` (see that module's
docstring for the step order and the contact rule) the simplest way: every
target is checked for visibility, every obstacle for contact.  It calls the same
controller (:func:`repatt_ros.core.policy.controller_step`), the same acoustics
(:func:`repatt_ros.core.signals.sense_intensities`) with the same generator, and the
same world rules (:mod:`sim_world.rules`: requests, the nest, the speakers, the goal),
so for a seed both worlds must produce identical trajectories;
``test/worlds/test_reference.py`` runs them side by side.
"""
from __future__ import annotations

import math

import numpy as np

from repatt_ros.core.policy import make_command, make_controller_state, make_observation, step_function, \
    wrap_angle
from repatt_ros.core.shapes import SHAPE_DISC
from repatt_ros.core.signals import sense_intensities
from repatt_ros.core.variants import ext_state_for
from sim_world.rules import (claims_target, CONTACT_EPS, deposit_allowed, emitter_table, finish_allowed,
                             nearest_visible, nearest_within, nest_is_obstacle, nest_reach, obstacle_contact,
                             pickup_allowed, pickup_reach, run_goal, seen_count, sense_blocked)
from sim_world.scenario import build_scenario


class ReferenceWorld:
    """Python-object world; ``step()`` advances one control step."""

    def __init__(self, params, seed=None):
        self.params = params
        self.p = params.core()
        self.seed = int(params.run.seed if seed is None else seed)
        self.rng = np.random.default_rng(self.seed)
        scn = build_scenario(params, self.rng, self.seed)
        self.half_x, self.half_y, self.nest_radius = scn.half_x, scn.half_y, scn.nest_radius
        self.x = [float(v) for v in scn.robot_x]
        self.y = [float(v) for v in scn.robot_y]
        self.heading = [float(v) for v in scn.robot_heading]
        n = len(self.x)
        self.carried = [0] * n
        self.processing = [False] * n
        self.bumped = [False] * n
        self.bump_normal = [0.0] * n
        self.tx = np.asarray(scn.targets, dtype=float).reshape(-1, 2)[:, 0].copy()  # m
        self.ty = np.asarray(scn.targets, dtype=float).reshape(-1, 2)[:, 1].copy()  # m
        self.on_ground = np.ones(len(self.tx), dtype=np.bool_)
        self.obstacles = [tuple(map(float, o)) for o in scn.obstacles]   # rows: code, x0, y0, x1, y1, e
        self.blockers = np.ascontiguousarray(scn.shapes, dtype=float).reshape(-1, 6)  # world.obstacles
        self.sources = scn.sources                                     # float [s, 3]: x, y, type k
        self.ex, self.ey, self.e_on = emitter_table(n, scn.sources)   # robots' rows set each step
        self.delivered = 0
        self.steps = 0
        self.goal = run_goal(len(self.tx), params.run.goal_fraction)   # None: no targets, no goal
        self.goal_step = None
        self.state = make_controller_state(n, self.p.queue, ext_state_for(params, n, self.seed))
        self.controller_step = step_function(self.state.ext)
        self.obs = make_observation(n)
        self.cmd = make_command(n)

    def _observe(self):
        o, n = self.obs, len(self.x)
        visible = self.on_ground.copy()          # less the targets claimed this step
        for i in range(n):
            o.x[i], o.y[i], o.heading[i] = self.x[i], self.y[i], self.heading[i]
            o.bumped[i], o.bump_normal[i] = self.bumped[i], self.bump_normal[i]
            o.carried[i], o.processing[i] = self.carried[i], self.processing[i]
            if self.p.block_sight:
                count, best = nearest_visible(self.tx, self.ty, visible, self.x[i], self.y[i],
                                              self.p.view_range, self.blockers)
            else:
                count, best = nearest_within(self.tx, self.ty, visible, self.x[i], self.y[i],
                                             self.p.view_range)
            o.n_seen[i] = seen_count(count, self.p.capacity)
            if best >= 0:
                o.target_x[i], o.target_y[i] = self.tx[best], self.ty[best]
                if claims_target(self.p.target_claims, self.processing[i], self.carried[i], self.p.capacity):
                    visible[best] = False
        self.ex[:n] = self.x
        self.ey[:n] = self.y
        if self.p.block_sound:
            sense_blocked(self.ex[:n].copy(), self.ey[:n].copy(), self.ex, self.ey, self.e_on, True,
                          self.p, self.rng, o.intensity, self.blockers)
        else:
            sense_intensities(self.ex[:n].copy(), self.ey[:n].copy(), self.ex, self.ey, self.e_on, True,
                              self.p, self.rng, o.intensity)

    def _requests(self):
        c, p = self.cmd, self.p
        reach = nest_reach(self.nest_radius, p.radius, CONTACT_EPS)
        for i in range(len(self.x)):
            if pickup_allowed(bool(c.pickup[i]), self.processing[i]):
                _, best = nearest_within(self.tx, self.ty, self.on_ground, self.x[i], self.y[i],
                                         pickup_reach(p.radius, p.pickup_margin))
                if best >= 0:
                    self.on_ground[best] = False
                    self.processing[i] = True
            if finish_allowed(bool(c.finish_pickup[i]), self.processing[i]):
                self.processing[i] = False
                self.carried[i] += 1
            if deposit_allowed(bool(c.deposit[i]), self.carried[i], self.x[i], self.y[i], reach):
                self.delivered += self.carried[i]
                self.carried[i] = 0
            self.e_on[i, 0] = c.speaker[i, 0]   # heard at the next step's readings
            self.e_on[i, 1] = c.speaker[i, 1]

    def _blocked(self, i, x, y, nx, ny):
        """(blocked?, outward normal) for robot i moving from (x, y) to (nx, ny)."""
        r = self.p.radius
        if nx > self.half_x - r and nx > x:
            return True, math.pi
        if nx < -self.half_x + r and nx < x:
            return True, 0.0
        if ny > self.half_y - r and ny > y:
            return True, -0.5 * math.pi
        if ny < -self.half_y + r and ny < y:
            return True, 0.5 * math.pi
        if self.nest_radius > 0.0 and nest_is_obstacle(int(self.cmd.state[i])):
            blocked, normal = obstacle_contact(SHAPE_DISC, 0.0, 0.0, 0.0, 0.0, self.nest_radius, r,
                                               x, y, nx, ny)
            if blocked:
                return True, normal
        for row in self.obstacles:
            blocked, normal = obstacle_contact(*row, r, x, y, nx, ny)
            if blocked:
                return True, normal
        discs = [(self.x[j], self.y[j], 2.0 * r) for j in range(len(self.x)) if j != i]
        for ox, oy, reach in discs:
            d2_new = (nx - ox) * (nx - ox) + (ny - oy) * (ny - oy)
            d2_old = (x - ox) * (x - ox) + (y - oy) * (y - oy)
            if d2_new < reach * reach and d2_new < d2_old:
                return True, math.atan2(y - oy, x - ox)
        return False, 0.0

    def _move(self):
        c, dt = self.cmd, self.p.dt
        for i in range(len(self.x)):
            self.bumped[i] = False
            self.heading[i] = float(wrap_angle(self.heading[i] + c.angular[i] * dt))
            step = c.linear[i] * dt
            if step == 0.0:
                continue
            x, y = self.x[i], self.y[i]
            nx = x + step * math.cos(self.heading[i])
            ny = y + step * math.sin(self.heading[i])
            blocked, normal = self._blocked(i, x, y, nx, ny)
            if blocked:
                self.bumped[i], self.bump_normal[i] = True, normal
            else:
                self.x[i], self.y[i] = nx, ny

    def step(self):
        """One control step; returns the poses after it, float [n, 3] (x, y, heading)."""
        self._observe()
        self.controller_step(self.state, self.obs, self.cmd, self.p, self.rng)
        self._requests()
        self._move()
        self.steps += 1
        if self.goal_step is None and self.goal is not None and self.delivered >= self.goal:
            self.goal_step = self.steps
        return np.column_stack([self.x, self.y, self.heading])
