"""A small abstract DEDS environment for fast, physics-free learner tests and demos.

:class:`AbstractDedsEnv` simulates a supervisor's automaton: from state ``s`` an allowed
action ``a`` leads to one of the predicted successors ``S(s, a)`` drawn with fixed
per-(s, a) probabilities, and reports a synthetic rotation / translation (a fixed
per-(s, a) mean plus seeded noise) in the same ``info`` keys as the physics env, so the
``turn``/``walk`` tasks apply unchanged. An action the supervisor does *not* allow makes
the robot fall with probability ``fall_prob`` (for the ablation). Same API as a gymnasium
env (``reset(seed=)`` / ``step(a)`` 5-tuple) without depending on gymnasium.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from supervisor.learning.gate import Gate, SupervisorLike


class AbstractDedsEnv:
    def __init__(
        self,
        supervisor: SupervisorLike,
        n_actions: int,
        initial: int,
        *,
        world_seed: int = 1234,
        noise: float = 0.2,
        fall_prob: float = 0.5,
        delay: float = 0.0,
    ) -> None:
        self.gate = Gate(supervisor, n_actions)
        self.n_actions = n_actions
        self.initial = initial
        self.world_seed = world_seed
        self.noise = noise
        self.fall_prob = fall_prob
        self.delay = delay
        self._params: dict[tuple[int, int], tuple[tuple[int, ...], np.ndarray, float, float,
                                                    float]] = {}
        self._rng = np.random.default_rng(0)
        self._state = initial

    @property
    def state(self) -> int:
        return self._state

    def _p(self, s: int, a: int) -> tuple[tuple[int, ...], np.ndarray, float, float, float]:
        got = self._params.get((s, a))
        if got is None:
            g = np.random.default_rng([self.world_seed, s, a])
            pred = self.gate.predicted(s, a)
            succ = tuple(sorted(pred)) if pred else (s,)
            probs = g.dirichlet(np.ones(len(succ)) * 0.5)
            rot = float(g.normal(0.0, 0.05))
            fwd = float(g.normal(0.0, 0.005))
            lat = float(g.normal(0.0, 0.005))
            got = (succ, probs, rot, fwd, lat)
            self._params[(s, a)] = got
        return got

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None
              ) -> tuple[dict[str, Any], dict[str, Any]]:
        if seed is not None:
            self._rng = np.random.default_rng(seed)
        self._state = self.initial
        return {"state": self._state}, {"state": self._state}

    def step(self, action: int) -> tuple[dict[str, Any], float, bool, bool, dict[str, Any]]:
        if self.delay > 0:
            time.sleep(self.delay)
        s, a = self._state, int(action)
        fall = False
        if not self.gate.is_allowed(s, a):
            fall = bool(self._rng.random() < self.fall_prob)
            succ: tuple[int, ...] = (s,)
            probs = np.ones(1)
            rot, fwd, lat = 0.0, 0.0, 0.0
        else:
            succ, probs, rot, fwd, lat = self._p(s, a)
        i = int(np.searchsorted(np.cumsum(probs), self._rng.random() * probs.sum(),
                                side="right"))
        s2 = succ[min(i, len(succ) - 1)]
        k = self.noise
        rot_o = rot * (1.0 + k * float(self._rng.normal()))
        fwd_o = fwd * (1.0 + k * float(self._rng.normal()))
        lat_o = lat * (1.0 + k * float(self._rng.normal()))
        self._state = s2
        # no feet: the stance is where the body is, so it moves with it
        info = {"state": s2, "rotation": rot_o, "translation_body": (fwd_o, lat_o),
                "translation_stance": (fwd_o, lat_o), "fall": fall}
        return {"state": s2}, 0.0, fall, False, info

    def save_state(self) -> tuple[int, Any]:
        """The current state and the noise stream's position (to fork the env)."""
        return self._state, self._rng.bit_generator.state

    def restore_state(self, saved: tuple[int, Any]) -> None:
        self._state = saved[0]
        self._rng.bit_generator.state = saved[1]

    def close(self) -> None:
        return None
