"""A slow, obviously-correct reference world: plain Python loops, no grid, no JIT of its own.

It implements the same world as :mod:`sim_world.engine.kernels` (see that module's
docstring for the step order and the contact rule) the simplest way: every
target is checked for visibility, every obstacle for contact.  It calls the same
controller (:func:`repatt_ros.core.policy.controller_step`) and the same acoustics
(:func:`repatt_ros.core.signals.sense_intensities`) with the same generator, so for a
seed both worlds must produce identical trajectories; ``test/test_reference.py``
runs them side by side.
"""
from __future__ import annotations

import math

import numpy as np

from repatt_ros.core.policy import HOMING, controller_step, make_command, make_controller_state, \
    make_observation, wrap_angle
from repatt_ros.core.signals import sense_intensities
from sim_world.scenario import build_scenario
from sim_world.rules import goal_count

CONTACT_EPS = 1e-9  # m, as in the engine


class ReferenceWorld:
    """Python-object world; ``step()`` advances one control step."""

    def __init__(self, params, seed=None):
        self.params = params
        self.p = params.core()
        self.seed = int(params.run.seed if seed is None else seed)
        self.rng = np.random.default_rng(self.seed)
        scn = build_scenario(params, self.rng)
        self.half_x, self.half_y, self.nest_radius = scn.half_x, scn.half_y, scn.nest_radius
        self.x = [float(v) for v in scn.robot_x]
        self.y = [float(v) for v in scn.robot_y]
        self.heading = [float(v) for v in scn.robot_heading]
        n = len(self.x)
        self.carried = [0] * n
        self.processing = [False] * n
        self.bumped = [False] * n
        self.bump_normal = [0.0] * n
        self.targets = [(float(a), float(b)) for a, b in scn.targets]
        self.on_ground = [True] * len(self.targets)
        self.obstacles = [tuple(map(float, o)) for o in scn.obstacle_xyr]
        self.sources = [tuple(map(float, s)) for s in scn.sources]
        self.speaker = [[False, False] for _ in range(n)]
        self.delivered = 0
        self.steps = 0
        self.goal = goal_count(len(self.targets), params.run.goal_fraction)
        self.goal_step = None
        self.state = make_controller_state(n, self.p.queue)
        self.obs = make_observation(n)
        self.cmd = make_command(n)

    def _nearest(self, x, y, radius):
        count, best, best_d2 = 0, -1, math.inf
        for t, (tx, ty) in enumerate(self.targets):
            if not self.on_ground[t]:
                continue
            d2 = (tx - x) * (tx - x) + (ty - y) * (ty - y)
            if d2 <= radius * radius:
                count += 1
                if d2 < best_d2:
                    best, best_d2 = t, d2
        return count, best

    def _observe(self):
        o, n = self.obs, len(self.x)
        for i in range(n):
            o.x[i], o.y[i], o.heading[i] = self.x[i], self.y[i], self.heading[i]
            o.bumped[i], o.bump_normal[i] = self.bumped[i], self.bump_normal[i]
            o.carried[i], o.processing[i] = self.carried[i], self.processing[i]
            count, best = self._nearest(self.x[i], self.y[i], self.p.view_range)
            o.n_seen[i] = count
            if best >= 0:
                o.target_x[i], o.target_y[i] = self.targets[best]
        ex = np.array(self.x + [s[0] for s in self.sources])
        ey = np.array(self.y + [s[1] for s in self.sources])
        e_on = np.zeros((len(ex), 2), dtype=np.bool_)
        for i in range(n):
            e_on[i, 0], e_on[i, 1] = self.speaker[i]
        for q, s in enumerate(self.sources):
            e_on[n + q, int(s[2])] = True
        sense_intensities(ex[:n].copy(), ey[:n].copy(), ex, ey, e_on, True, self.p, self.rng,
                          o.intensity)

    def _requests(self):
        c, p = self.cmd, self.p
        for i in range(len(self.x)):
            if c.pickup[i] and not self.processing[i]:
                _, best = self._nearest(self.x[i], self.y[i], p.radius + CONTACT_EPS)
                if best >= 0:
                    self.on_ground[best] = False
                    self.processing[i] = True
            if c.finish_pickup[i] and self.processing[i]:
                self.processing[i] = False
                self.carried[i] += 1
            if c.deposit[i] and self.carried[i] > 0:
                reach = self.nest_radius + p.radius + CONTACT_EPS
                if self.x[i] * self.x[i] + self.y[i] * self.y[i] <= reach * reach:
                    self.delivered += self.carried[i]
                    self.carried[i] = 0
            self.speaker[i] = [bool(c.speaker[i, 0]), bool(c.speaker[i, 1])]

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
        discs = []
        if self.nest_radius > 0.0 and self.cmd.state[i] != HOMING:
            discs.append((0.0, 0.0, self.nest_radius + r))
        discs += [(ox, oy, orad + r) for ox, oy, orad in self.obstacles]
        discs += [(self.x[j], self.y[j], 2.0 * r) for j in range(len(self.x)) if j != i]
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
        controller_step(self.state, self.obs, self.cmd, self.p, self.rng)
        self._requests()
        self._move()
        self.steps += 1
        if self.goal_step is None and self.delivered >= self.goal:
            self.goal_step = self.steps
        return np.column_stack([self.x, self.y, self.heading])
