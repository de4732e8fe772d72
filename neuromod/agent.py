"""A step-at-a-time SARSA(lambda) agent, for worlds that are not the grid kernel's.

The physical robot (through the discretizer) and the Gymnasium environments
hand over one state at a time, so they cannot use the whole-session kernel.
This agent runs the same algorithm as ``neuromod.sarsa._train``, with the
same conventions (two uniforms per action, accumulating traces reset per
episode, parameters set before each choice), and is itself the plain-Python
reference the kernel is tested against (``neuromod.training_reference``).

A parameter source answers (alpha, gamma, lambda), or with a fourth value,
epsilon, which the next choice then uses instead of the agent's fixed
epsilon (a four-output GRN; beyond the paper). The Q-table has the paper's
6561 states, or 5 x 6561 for the nearest-dirt state (``neuromod.nearest_dirt``),
whose paper part is what the GRN perceives.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

from basekit.cells import DIRTY, OBSTRUCTED
from neuromod.grid import N_ACTIONS, N_STATES, decode_state
from neuromod.grn import EPSILON_INDEX, N_MODULATED
from neuromod.nearest_dirt import N_STATES_NEAREST

ParamSource = Callable[[Sequence[float]], Sequence[float]]


def view_inputs(reward: float, view: Sequence[int]) -> tuple[float, float, float]:
    """The GRN's inputs: the reward just received, the fractions of the 8 view cells dirty and obstructed."""
    view = list(view)
    return (float(reward), view.count(DIRTY) / len(view), view.count(OBSTRUCTED) / len(view))


def choose(q_row: Sequence[float], u_explore: float, u_pick: float, epsilon: float) -> int:
    """Epsilon-greedy from two uniforms; u_pick also breaks greedy ties uniformly."""
    if u_explore < epsilon:
        return min(int(u_pick * N_ACTIONS), N_ACTIONS - 1)
    best = max(q_row)
    ties = [a for a in range(N_ACTIONS) if q_row[a] == best]
    return ties[min(int(u_pick * len(ties)), len(ties) - 1)]


class FixedParams:
    """alpha, gamma, lambda (and, when given, epsilon) that never change."""

    def __init__(self, alpha: float, gamma: float, lam: float, epsilon: float | None = None):
        self.values = tuple(float(v) for v in (alpha, gamma, lam) + (() if epsilon is None else (epsilon,)))

    def __call__(self, inputs) -> tuple[float, ...]:
        return self.values


class GRNParams:
    """alpha, gamma, lambda (and epsilon) from a GRN: STEPS_PER_ACTION steps with the inputs before every action.

    The network is reset and warmed up (WARMUP_STEPS, inputs held at 0) once, at
    construction; its state then carries across episodes, as in training.
    A four-output genome's epsilon is answered too unless ``epsilon=False``
    (the agent then explores with its fixed epsilon).
    """

    def __init__(self, genome, warmup: int | None = None, steps_per_action: int | None = None,
                 epsilon: bool = True):
        from neuromod.grn import GRN, STEPS_PER_ACTION, WARMUP_STEPS

        self.grn = GRN(genome)
        self.grn.reset()
        self.grn.warm_up(WARMUP_STEPS if warmup is None else warmup)
        self.steps_per_action = STEPS_PER_ACTION if steps_per_action is None else steps_per_action
        self.width = genome.n_modulated if epsilon else N_MODULATED
        self.values = self.grn.outputs()[:self.width]

    def __call__(self, inputs) -> tuple[float, ...]:
        self.grn.step(inputs, self.steps_per_action)
        self.values = self.grn.outputs()[:self.width]
        return self.values


class SarsaAgent:
    """SARSA(lambda) with accumulating traces over a 6561 x 4 (or 32805 x 4) table, one step at a time.

    ``learn=False`` freezes the table (the parameter source still runs, so a
    GRN's modulation can be watched). Q is a list of lists: plain Python
    floats make this the obvious reference the kernel is checked against.
    """

    def __init__(self, Q, epsilon: float = 0.1, params: ParamSource | None = None, learn: bool = True):
        Q = np.asarray(Q, dtype=np.float64)
        if Q.shape not in ((N_STATES, N_ACTIONS), (N_STATES_NEAREST, N_ACTIONS)):
            raise ValueError(f"Q-table has shape {Q.shape}, expected {(N_STATES, N_ACTIONS)} "
                             f"or {(N_STATES_NEAREST, N_ACTIONS)} (nearest-dirt)")
        self.q = [list(map(float, row)) for row in Q]
        self.epsilon = float(epsilon)
        self.params = params if params is not None else FixedParams(0.1, 0.9, 0.7)
        self.learn = learn
        self.values = getattr(self.params, "values", (0.0,) * N_MODULATED)
        self.traces: dict[tuple[int, int], float] = {}

    @property
    def Q(self) -> np.ndarray:
        return np.array(self.q)

    def _ask(self, reward: float, state: int) -> tuple[float, ...]:
        """The source's parameters for what the GRN perceives of ``state`` (its paper part) and ``reward``."""
        return tuple(self.params(view_inputs(reward, decode_state(state % N_STATES))))

    def _epsilon(self, values) -> float:
        return values[EPSILON_INDEX] if len(values) > N_MODULATED else self.epsilon

    def begin(self, state: int, uniforms: Sequence[float], reward: float = 0.0) -> int:
        """Start an episode in ``state``: traces cleared, the parameter source sees the state, first action."""
        self.traces = {}
        values = self._ask(reward, state)
        self.state = int(state)
        self.action = choose(self.q[self.state], uniforms[0], uniforms[1], self._epsilon(values))
        return self.action

    def step(self, reward: float, state: int, uniforms: Sequence[float]) -> int:
        """The last action earned ``reward`` and led to ``state``: update, and return the next action."""
        state = int(state)
        self.values = self._ask(reward, state)
        alpha, gamma, lam = self.values[:N_MODULATED]
        action = choose(self.q[state], uniforms[0], uniforms[1], self._epsilon(self.values))
        if self.learn:
            s, a = self.state, self.action
            td = reward + gamma * self.q[state][action] - self.q[s][a]
            self.traces[(s, a)] = self.traces.get((s, a), 0.0) + 1.0
            for (ts, ta), e in self.traces.items():
                self.q[ts][ta] += alpha * td * e
                self.traces[(ts, ta)] = e * (gamma * lam)
        self.state, self.action = state, action
        return action
