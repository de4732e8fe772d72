"""Gene regulatory network: the genome file, the dynamics, and a plain-Python yardstick.

The model is Cussat-Blanc's variant of Banzhaf's GRN exactly as the authors'
Java code (GRNEAT ``GRNModel.evolve``/``updateSignatures``) computes it:

- tags ``id``, ``enh``, ``inh`` are integers in [0, 32); beta, delta in [0.5, 2];
- ``u+[j,k] = 32 - |enh_j - id_k|``, ``u-`` likewise with ``inh_j``; one
  maximum per matrix over all pairs; factors ``exp(beta u - u_max)``;
- regulators are every protein except the outputs; inputs are not regulated
  and hold the values the environment sets;
- one step: ``c_j <- max(0, c_j + delta/N sum_k c_k (E - I)[j,k])`` for every
  non-input j from the old concentrations, then the non-input concentrations
  are divided by their sum (unless it is 0); reset sets every protein to 1/N.

``E - I`` is computed once per genome with zero rows for the inputs and zero
columns for the outputs, so a step is one matrix-vector product. Genomes list
3 inputs (reward, dirt fraction, obstacle fraction), 4 outputs (alpha, gamma,
lambda, threshold), then the regulatory proteins. A genome with 5 outputs
(alpha, gamma, lambda, epsilon, threshold) also modulates the exploration rate
(beyond the paper; loaders refuse it unless asked). See docs/GRN.md.
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numba import njit

from basekit.errors import InputError
from basekit.userfiles import parse_json, read_json

N_INPUTS = 3
TAG_SIZE = 32  # p in eq. (4): tags are integers in [0, TAG_SIZE)
MAX_PROTEINS = 200
"""Largest genome a file may hold: four times evolution's growth cap; a GRN step costs N^2 (docs/LIMITS.md)."""
BETA_RANGE = (0.5, 2.0)
DELTA_RANGE = (0.5, 2.0)
INPUT, OUTPUT, REGULATORY = "input", "output", "regulatory"
TYPES = (INPUT, OUTPUT, REGULATORY)
INPUT_NAMES = ("reward", "dirt_fraction", "obstacle_fraction")
# The GRN's output table: the agent parameters it sets, in output order, then the
# threshold protein each is measured against (C / (C + C_threshold)). Everything
# that holds one value per modulated parameter is sized from it.
# The paper's genomes modulate alpha, gamma, lambda; a genome with one more output protein
# also modulates the exploration rate epsilon (Doya 2002's fourth meta-parameter; beyond
# the paper, off unless asked for). The threshold is always the last output.
MODULATED = ("alpha", "gamma", "lambda")
N_MODULATED = len(MODULATED)
EPSILON = "epsilon"
MODULATED_WITH_EPSILON = (*MODULATED, EPSILON)
EPSILON_INDEX = N_MODULATED  # where epsilon sits among a four-output genome's modulated parameters
OUTPUT_NAMES = (*MODULATED, "threshold")
N_OUTPUTS = len(OUTPUT_NAMES)
THRESHOLD_OUTPUT = N_MODULATED
EPSILON_FLAG = "--modulate-epsilon"  # the neuromod flag that asks for four-output genomes


def modulated_names(with_epsilon: bool) -> tuple[str, ...]:
    """The parameters a genome modulates: the paper's three, or those and epsilon."""
    return MODULATED_WITH_EPSILON if with_epsilon else MODULATED


def output_names(with_epsilon: bool) -> tuple[str, ...]:
    """A genome's output proteins in order: its modulated parameters, then the threshold."""
    return (*modulated_names(with_epsilon), "threshold")
WARMUP_STEPS = 50  # the paper: "run with no inputs for 50 steps" before use
STEPS_PER_ACTION = 5  # Table I: GRN steps before every action


@njit(cache=True)
def _grn_steps(W, conc, n_inputs, n_outputs, inputs, delta, n_steps, scratch):
    """Advance ``conc`` in place by ``n_steps`` Euler steps with the inputs held.

    W is E - I with zero columns for outputs (they do not regulate) and zero
    rows for inputs (they are not regulated); scratch has the length of conc.
    The product is accumulated column by column: every target keeps its own
    sum, added to in regulator order exactly as a row-by-row dot product
    would, but the targets are independent (no chain of dependent additions),
    and columns of zero concentration are skipped (evolved networks switch
    many proteins off), as are the output columns. Skipping a zero term leaves
    a sum bit for bit unchanged. Fastest with W in Fortran order (GRN.W).
    """
    n = conc.shape[0]
    for i in range(n_inputs):
        conc[i] = inputs[i]
    first_reg = n_inputs + n_outputs
    rate = delta / n
    for _ in range(n_steps):
        for j in range(n_inputs, n):
            scratch[j] = 0.0
        for k in range(n):
            if n_inputs <= k < first_reg:
                continue
            ck = conc[k]
            if ck == 0.0:
                continue
            for j in range(n_inputs, n):
                scratch[j] += W[j, k] * ck
        total = 0.0
        for j in range(n_inputs, n):
            value = conc[j] + rate * scratch[j]
            if value < 0.0:
                value = 0.0
            scratch[j] = value
            total += value
        if total > 0.0:
            for j in range(n_inputs, n):
                conc[j] = scratch[j] / total
        else:
            for j in range(n_inputs, n):
                conc[j] = scratch[j]


@njit(cache=True)
def _grn_outputs(conc, first_output, params):
    """The len(params) modulated parameters C / (C + C_threshold) into ``params`` (0 when both are 0).

    The threshold is the output protein after them (index first_output + len(params)).
    """
    n_modulated = params.shape[0]
    threshold = conc[first_output + n_modulated]
    for i in range(n_modulated):
        c = conc[first_output + i]
        denom = c + threshold
        params[i] = c / denom if denom > 0.0 else 0.0


@dataclass(frozen=True)
class Protein:
    id: int
    enh: int
    inh: int
    type: str

    def to_dict(self) -> dict:
        return {"id": self.id, "enh": self.enh, "inh": self.inh, "type": self.type}


def _is_int(value) -> bool:
    return isinstance(value, (int, np.integer)) and not isinstance(value, bool)


def _is_number(value) -> bool:
    return isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(value, bool)


@dataclass(frozen=True)
class Genome:
    """beta, delta and the proteins, in the order inputs, outputs, regulatory."""

    beta: float
    delta: float
    proteins: tuple[Protein, ...]

    def __post_init__(self):
        _validate(self, "<genome>")

    @property
    def size(self) -> int:
        return len(self.proteins)

    @property
    def n_outputs(self) -> int:
        """Output proteins: 4 (alpha, gamma, lambda, threshold) or 5 (epsilon before the threshold)."""
        return sum(p.type == OUTPUT for p in self.proteins)

    @property
    def modulates_epsilon(self) -> bool:
        return self.n_outputs == N_OUTPUTS + 1

    @property
    def modulated(self) -> tuple[str, ...]:
        """The parameters this genome sets, in output order."""
        return modulated_names(self.modulates_epsilon)

    @property
    def n_modulated(self) -> int:
        return self.n_outputs - 1

    @property
    def n_regulatory(self) -> int:
        return len(self.proteins) - N_INPUTS - self.n_outputs

    def tags(self) -> np.ndarray:
        """(N, 3) int array of id, enh, inh."""
        return np.array([(p.id, p.enh, p.inh) for p in self.proteins], dtype=np.int64)

    def to_dict(self) -> dict:
        return {"beta": float(self.beta), "delta": float(self.delta),
                "proteins": [p.to_dict() for p in self.proteins]}

    def to_json(self, meta: dict | None = None) -> str:
        """The genome file: one protein per line, an optional free ``meta`` block at the end."""
        return genome_text({**self.to_dict(), **({"meta": meta} if meta is not None else {})})

    @classmethod
    def from_json(cls, source, epsilon: bool = False) -> Genome:
        """Load a genome from a path, a JSON string, or an already parsed dict; validate every field.

        ``epsilon`` says which kind is expected: False (default) the paper's
        three-output genome, True one that also modulates epsilon; the other
        kind is an InputError (see :func:`expect_outputs`).
        """
        if isinstance(source, dict):
            return genome_from_dict(source, "<genome>", epsilon)
        if isinstance(source, (str, Path)) and not (isinstance(source, str) and source.lstrip().startswith("{")):
            return genome_from_dict(read_json(source, error=InputError), str(source), epsilon)
        if isinstance(source, str):
            return genome_from_dict(parse_json(source, "<genome>", error=InputError), "<genome>", epsilon)
        raise InputError(f"expected a path, JSON text or dict, got {type(source).__name__}", "<genome>")


def genome_text(data: dict) -> str:
    """JSON text of a genome dict, laid out for reading: one protein per line."""
    lines = ["{", f' "beta": {json.dumps(data["beta"])},', f' "delta": {json.dumps(data["delta"])},',
             ' "proteins": [']
    lines.append(",\n".join("  " + json.dumps(p) for p in data["proteins"]))
    lines.append(" ]" + ("," if "meta" in data else ""))
    if "meta" in data:
        meta = json.dumps(data["meta"], indent=1).replace("\n", "\n ")
        lines.append(f' "meta": {meta}')
    return "\n".join(lines) + "\n}\n"


def expect_outputs(genome: Genome, epsilon: bool | None, source: str) -> Genome:
    """The genome, if it is the kind expected: three outputs (epsilon False), four (True), either (None)."""
    if epsilon is None or genome.modulates_epsilon == bool(epsilon):
        return genome
    have = f"has {genome.n_outputs} output proteins ({', '.join(output_names(genome.modulates_epsilon))})"
    if genome.modulates_epsilon:
        raise InputError(f"{have}: a four-output genome that modulates epsilon, where a three-output one "
                         f"(alpha, gamma, lambda) is expected; neuromod's {EPSILON_FLAG} takes it", source, "proteins")
    raise InputError(f"{have}: a three-output genome, where {EPSILON_FLAG} needs a four-output one "
                     f"({', '.join(output_names(True))})", source, "proteins")


def genome_from_dict(data, source: str = "<genome>", epsilon: bool | None = False) -> Genome:
    """A validated genome from a parsed dict; ``epsilon`` as in :func:`expect_outputs`."""
    if not isinstance(data, dict):
        raise InputError("must be a JSON object with beta, delta and proteins", source)
    for key in ("beta", "delta", "proteins"):
        if key not in data:
            raise InputError("missing", source, key)
    unknown = sorted(set(data) - {"beta", "delta", "proteins", "meta"})
    if unknown:
        raise InputError(f"unknown field(s) {', '.join(unknown)} (allowed: beta, delta, proteins, meta)",
                         source, unknown[0])
    for key, (lo, hi) in (("beta", BETA_RANGE), ("delta", DELTA_RANGE)):
        value = data[key]
        if not _is_number(value):
            raise InputError(f"must be a number, got {value!r}", source, key)
        if not (lo <= float(value) <= hi):  # NaN fails this too
            raise InputError(f"must be in [{lo}, {hi}], got {value!r}", source, key)
    raw = data["proteins"]
    if not isinstance(raw, list):
        raise InputError("must be a list of proteins", source, "proteins")
    if len(raw) > MAX_PROTEINS:
        raise InputError(f"has {len(raw)} proteins, more than the {MAX_PROTEINS} a genome may hold", source,
                         "proteins")
    proteins = []
    for i, p in enumerate(raw):
        where = f"proteins[{i}]"
        if not isinstance(p, dict):
            raise InputError("must be an object with id, enh, inh, type", source, where)
        for key in ("id", "enh", "inh", "type"):
            if key not in p:
                raise InputError("missing", source, f"{where}.{key}")
        extra = sorted(set(p) - {"id", "enh", "inh", "type"})
        if extra:
            raise InputError(f"unknown field(s) {', '.join(extra)}", source, f"{where}.{extra[0]}")
        for key in ("id", "enh", "inh"):
            if not _is_int(p[key]):
                raise InputError(f"must be an integer, got {p[key]!r}", source, f"{where}.{key}")
        if p["type"] not in TYPES:
            raise InputError(f"must be one of {', '.join(TYPES)}, got {p['type']!r}", source, f"{where}.type")
        proteins.append(Protein(int(p["id"]), int(p["enh"]), int(p["inh"]), p["type"]))
    genome = object.__new__(Genome)
    object.__setattr__(genome, "beta", float(data["beta"]))
    object.__setattr__(genome, "delta", float(data["delta"]))
    object.__setattr__(genome, "proteins", tuple(proteins))
    _validate(genome, source)
    return expect_outputs(genome, epsilon, source)


def _validate(genome: Genome, source: str) -> None:
    for key, (lo, hi) in (("beta", BETA_RANGE), ("delta", DELTA_RANGE)):
        value = getattr(genome, key)
        if not _is_number(value) or not (lo <= float(value) <= hi):
            raise InputError(f"must be a number in [{lo}, {hi}], got {value!r}", source, key)
    types = [p.type for p in genome.proteins]
    for i, p in enumerate(genome.proteins):
        if p.type not in TYPES:
            raise InputError(f"must be one of {', '.join(TYPES)}, got {p.type!r}", source, f"proteins[{i}].type")
        for key in ("id", "enh", "inh"):
            value = getattr(p, key)
            if not _is_int(value):
                raise InputError(f"must be an integer, got {value!r}", source, f"proteins[{i}].{key}")
            if not 0 <= value < TAG_SIZE:
                raise InputError(f"must be in [0, {TAG_SIZE}), got {value}", source, f"proteins[{i}].{key}")
    n_in, n_out = types.count(INPUT), types.count(OUTPUT)
    if n_in != N_INPUTS:
        raise InputError(f"has {n_in} input proteins, expected {N_INPUTS} ({', '.join(INPUT_NAMES)})",
                         source, "proteins")
    if n_out not in (N_OUTPUTS, N_OUTPUTS + 1):
        raise InputError(f"has {n_out} output proteins, expected {N_OUTPUTS} ({', '.join(OUTPUT_NAMES)}) or, "
                         f"to modulate epsilon too, {N_OUTPUTS + 1} ({', '.join(output_names(True))})",
                         source, "proteins")
    expected = [INPUT] * N_INPUTS + [OUTPUT] * n_out + [REGULATORY] * (len(types) - N_INPUTS - n_out)
    if types != expected:
        first = next(i for i, (a, b) in enumerate(zip(types, expected)) if a != b)
        raise InputError("proteins must be listed inputs, then outputs, then regulatory proteins",
                         source, f"proteins[{first}].type")


def interaction_matrix(genome: Genome) -> np.ndarray:
    """W = E - I (N x N) with zero rows for inputs and zero columns for outputs."""
    tags = genome.tags()
    ids, enh, inh = tags[:, 0], tags[:, 1], tags[:, 2]
    u_enh = (TAG_SIZE - np.abs(enh[:, None] - ids[None, :])).astype(np.float64)
    u_inh = (TAG_SIZE - np.abs(inh[:, None] - ids[None, :])).astype(np.float64)
    # One maximum over the whole matrix, as in the authors' updateSignatures.
    W = np.exp(genome.beta * u_enh - u_enh.max()) - np.exp(genome.beta * u_inh - u_inh.max())
    W[:N_INPUTS, :] = 0.0
    W[:, N_INPUTS:N_INPUTS + genome.n_outputs] = 0.0
    return np.ascontiguousarray(W)


def _check_inputs(inputs) -> np.ndarray:
    try:
        arr = np.asarray(inputs, dtype=np.float64).reshape(-1)
    except (TypeError, ValueError):
        raise InputError(f"must be {N_INPUTS} numbers, got {inputs!r}", None, "inputs") from None
    if arr.shape != (N_INPUTS,) or not np.all(np.isfinite(arr)):
        raise InputError(f"must be {N_INPUTS} finite numbers, got {inputs!r}", None, "inputs")
    return arr


class GRN:
    """A genome's network with its concentrations; the fast kernel behind a checked API."""

    def __init__(self, genome: Genome):
        if not isinstance(genome, Genome):
            raise TypeError(f"GRN needs a Genome, got {type(genome).__name__}")
        self.genome = genome
        # Fortran order: the kernel runs down W's columns.
        self.W = np.asfortranarray(interaction_matrix(genome))
        self.W.setflags(write=False)
        self.n = genome.size
        self.n_outputs = genome.n_outputs
        self._conc = np.empty(self.n)
        self._scratch = np.empty(self.n)
        self._params = np.zeros(genome.n_modulated)
        self.reset()

    def reset(self) -> None:
        self._conc[:] = 1.0 / self.n

    def step(self, inputs: Sequence[float], n: int = 1) -> None:
        """n steps with ``inputs`` (reward, dirt fraction, obstacle fraction) held on the input proteins."""
        if not (_is_int(n) and n >= 0):
            raise InputError(f"must be a non-negative integer, got {n!r}", None, "n")
        _grn_steps(self.W, self._conc, N_INPUTS, self.n_outputs, _check_inputs(inputs), float(self.genome.delta), int(n),
                   self._scratch)

    def warm_up(self, n: int = WARMUP_STEPS) -> None:
        """The paper's warm-up "with no inputs": the input proteins held at 0 for n steps."""
        self.step((0.0, 0.0, 0.0), n)

    @property
    def concentrations(self) -> np.ndarray:
        return self._conc.copy()

    @concentrations.setter
    def concentrations(self, values) -> None:
        arr = np.asarray(values, dtype=np.float64)
        if arr.shape != (self.n,) or not np.all(np.isfinite(arr)) or np.any(arr < 0):
            raise InputError(f"must be {self.n} finite non-negative numbers", None, "concentrations")
        self._conc[:] = arr

    def outputs(self) -> tuple[float, ...]:
        """(alpha, gamma, lambda[, epsilon]) = C / (C + C_threshold) of the outputs before the threshold."""
        _grn_outputs(self._conc, N_INPUTS, self._params)
        return tuple(float(v) for v in self._params)


class ReferenceGRN:
    """Slow, obvious plain Python: factors from the tags per pair, one protein at a time.

    Same contract as GRN. It sums the regulators in index order with the
    precomputed difference E - I per pair, like the kernel, so the two agree
    to rounding of exp alone (tested to 1e-12).
    """

    def __init__(self, genome: Genome):
        self.genome = genome
        prots = genome.proteins
        n = len(prots)
        u_enh = [[TAG_SIZE - abs(a.enh - b.id) for b in prots] for a in prots]
        u_inh = [[TAG_SIZE - abs(a.inh - b.id) for b in prots] for a in prots]
        max_enh = max(max(row) for row in u_enh)
        max_inh = max(max(row) for row in u_inh)
        beta = genome.beta
        self.is_input = [p.type == INPUT for p in prots]
        self.regulates = [p.type != OUTPUT for p in prots]
        self.w = [[math.exp(beta * u_enh[j][k] - max_enh) - math.exp(beta * u_inh[j][k] - max_inh)
                   for k in range(n)] for j in range(n)]
        self.n = n
        self.reset()

    def reset(self) -> None:
        self.c = [1.0 / self.n] * self.n

    def step(self, inputs, n: int = 1) -> None:
        inputs = [float(x) for x in inputs]
        for i in range(N_INPUTS):
            self.c[i] = inputs[i]
        rate = self.genome.delta / self.n
        for _ in range(n):
            new = list(self.c)
            for j in range(self.n):
                if self.is_input[j]:
                    continue
                acc = 0.0
                for k in range(self.n):
                    if self.regulates[k]:
                        acc += self.w[j][k] * self.c[k]
                new[j] = max(0.0, self.c[j] + rate * acc)
            total = sum(new[j] for j in range(self.n) if not self.is_input[j])
            if total != 0.0:
                for j in range(self.n):
                    if not self.is_input[j]:
                        new[j] /= total
            self.c = new

    def warm_up(self, n: int = WARMUP_STEPS) -> None:
        self.step((0.0, 0.0, 0.0), n)

    @property
    def concentrations(self) -> np.ndarray:
        return np.array(self.c)

    def outputs(self) -> tuple[float, ...]:
        n_modulated = self.genome.n_modulated
        thr = self.c[N_INPUTS + n_modulated]
        out = []
        for i in range(n_modulated):
            c = self.c[N_INPUTS + i]
            out.append(c / (c + thr) if c + thr > 0.0 else 0.0)
        return tuple(out)


def random_protein(rng: np.random.Generator, kind: str) -> Protein:
    ids = rng.integers(0, TAG_SIZE, size=3)
    return Protein(int(ids[0]), int(ids[1]), int(ids[2]), kind)


def random_genome(rng: np.random.Generator, n_regulatory: int, epsilon: bool = False) -> Genome:
    """Tags uniform in [0, 32), beta and delta uniform in their ranges; ``epsilon``: a four-output genome."""
    kinds = [INPUT] * N_INPUTS + [OUTPUT] * (N_OUTPUTS + bool(epsilon)) + [REGULATORY] * n_regulatory
    proteins = tuple(random_protein(rng, k) for k in kinds)
    beta = float(rng.uniform(*BETA_RANGE))
    delta = float(rng.uniform(*DELTA_RANGE))
    return Genome(beta, delta, proteins)
