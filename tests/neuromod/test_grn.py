"""The GRN: hand-computed steps, kernel against the plain-Python reference, invariants, genome files."""

import json
import math

import numpy as np
import pytest

from basekit.errors import InputError
from tests.support import GENOMES
from neuromod.grn import GRN, Genome, Protein, ReferenceGRN, interaction_matrix, random_genome

IN, OUT, REG = "input", "output", "regulatory"


def tiny() -> Genome:
    """Every id 0, so u+[j,k] = 32 - enh_j and (with beta 1) E[j,.] = exp(min enh - enh_j)."""
    return Genome(1.0, 1.0, (
        Protein(0, 0, 0, IN), Protein(0, 0, 0, IN), Protein(0, 0, 0, IN),
        Protein(0, 0, 1, OUT),   # alpha: E - I = 1 - e^-1
        Protein(0, 1, 0, OUT),   # gamma: e^-1 - 1
        Protein(0, 0, 0, OUT),   # lambda: 0
        Protein(0, 2, 0, OUT),   # threshold: e^-2 - 1
        Protein(0, 0, 2, REG),   # regulatory: 1 - e^-2
    ))


def test_one_step_by_hand():
    grn = GRN(tiny())
    grn.step((1.0, 0.5, 0.25))
    # Regulators are the inputs and the regulatory protein: their sum is 1 + 0.5 + 0.25 + 1/8.
    reg_sum = 1.875
    rate = 1.0 / 8
    raw = [0.125 + rate * w * reg_sum for w in
           (1 - math.exp(-1), math.exp(-1) - 1, 0.0, math.exp(-2) - 1, 1 - math.exp(-2))]
    raw = [max(0.0, v) for v in raw]
    assert raw[1] == 0.0 and raw[3] == 0.0  # gamma and threshold are floored at 0
    total = sum(raw)
    expected = [1.0, 0.5, 0.25] + [v / total for v in raw]
    np.testing.assert_allclose(grn.concentrations, expected, rtol=0, atol=1e-15)
    # alpha = C/(C + 0) = 1; gamma = 0/(0 + 0) is mapped to 0; lambda = C/(C + 0) = 1.
    assert grn.outputs() == pytest.approx((1.0, 0.0, 1.0))


def test_all_tags_equal_only_normalises():
    g = Genome(2.0, 2.0, tuple(Protein(5, 5, 5, t) for t in [IN] * 3 + [OUT] * 4 + [REG] * 2))
    assert not interaction_matrix(g).any()  # E == I exactly
    grn = GRN(g)
    grn.step((0.3, 0.2, 0.1), 3)
    np.testing.assert_allclose(grn.concentrations[3:], 1 / 6)
    np.testing.assert_allclose(grn.concentrations[:3], (0.3, 0.2, 0.1))


def test_matrix_structure():
    g = random_genome(np.random.default_rng(0), 5)
    W = interaction_matrix(g)
    assert W.shape == (12, 12)
    assert not W[:3].any() and not W[:, 3:7].any()
    assert np.abs(W).max() <= math.exp(32)


def test_reset_and_warm_up():
    grn = GRN(random_genome(np.random.default_rng(1), 3))
    grn.step((1, 1, 1), 7)
    grn.reset()
    np.testing.assert_array_equal(grn.concentrations, np.full(10, 0.1))
    grn.warm_up()
    assert not grn.concentrations[:3].any()  # "no inputs": the input proteins are held at 0


def test_kernel_matches_reference():
    rng = np.random.default_rng(2)
    worst = 0.0
    for i in range(150):
        g = random_genome(rng, int(rng.integers(0, 25)))
        if i % 3 == 0:
            g = Genome(2.0, 2.0, g.proteins)  # the largest factors, e^32
        fast, slow = GRN(g), ReferenceGRN(g)
        fast.warm_up()
        slow.warm_up()
        for _ in range(30):
            inputs = (float(rng.integers(0, 2)), rng.random(), rng.random())
            fast.step(inputs, 5)
            slow.step(inputs, 5)
            worst = max(worst, float(np.abs(fast.concentrations - slow.concentrations).max()))
            assert fast.outputs() == pytest.approx(slow.outputs(), abs=1e-12)
    assert worst < 1e-12


def test_invariants_and_no_overflow_for_thousands_of_genomes():
    rng = np.random.default_rng(3)
    for i in range(3000):
        g = random_genome(rng, int(rng.integers(0, 44)))
        if i % 2 == 0:
            g = Genome(float(rng.choice([0.5, 2.0])), float(rng.choice([0.5, 2.0])), g.proteins)
        grn = GRN(g)
        assert np.all(np.isfinite(grn.W))
        grn.warm_up()
        for _ in range(4):
            inputs = (float(rng.integers(0, 2)), rng.random(), rng.random())
            grn.step(inputs, 5)
            c = grn.concentrations
            assert np.all(np.isfinite(c)) and np.all(c >= 0)
            np.testing.assert_array_equal(c[:3], inputs)
            total = c[3:].sum()
            assert total == 0.0 or abs(total - 1.0) < 1e-12
            assert all(0.0 <= x <= 1.0 for x in grn.outputs())


def test_step_rejects_bad_inputs():
    grn = GRN(tiny())
    for bad in ((1, 2), (0, float("nan"), 0), "abc", (0, 0, 0, 0)):
        with pytest.raises(InputError):
            grn.step(bad)
    with pytest.raises(InputError):
        grn.step((0, 0, 0), n=-1)


def test_json_round_trip(tmp_path):
    g = random_genome(np.random.default_rng(4), 6)
    path = tmp_path / "g.json"
    path.write_text(g.to_json())
    assert Genome.from_json(path) == g
    assert Genome.from_json(str(path)) == g
    assert Genome.from_json(json.loads(g.to_json())) == g
    assert Genome.from_json(g.to_json()) == g


def _good() -> dict:
    return json.loads(tiny().to_json())


def _set(d, path, value):
    cur = d
    for key in path[:-1]:
        cur = cur[key]
    if value is KeyError:
        del cur[path[-1]]
    else:
        cur[path[-1]] = value
    return d


BAD = [
    (("beta",), KeyError, "beta"),
    (("delta",), KeyError, "delta"),
    (("proteins",), KeyError, "proteins"),
    (("beta",), "1.0", "beta"),
    (("beta",), True, "beta"),
    (("beta",), 2.5, "beta"),
    (("beta",), float("nan"), "beta"),
    (("delta",), 0.49, "delta"),
    (("delta",), float("inf"), "delta"),
    (("proteins",), {}, "proteins"),
    (("proteins", 0), 5, "proteins[0]"),
    (("proteins", 0, "id"), KeyError, "proteins[0].id"),
    (("proteins", 1, "enh"), 32, "proteins[1].enh"),
    (("proteins", 2, "inh"), -1, "proteins[2].inh"),
    (("proteins", 3, "id"), 1.5, "proteins[3].id"),
    (("proteins", 3, "id"), True, "proteins[3].id"),
    (("proteins", 4, "type"), "hidden", "proteins[4].type"),
    (("proteins", 4, "colour"), "red", "proteins[4].colour"),
    (("extra",), 1, "extra"),
]


@pytest.mark.parametrize("path,value,field", BAD)
def test_bad_genomes_name_file_and_field(tmp_path, path, value, field):
    f = tmp_path / "bad.json"
    f.write_text(json.dumps(_set(_good(), path, value)))
    with pytest.raises(InputError) as err:
        Genome.from_json(f)
    assert str(f) in str(err.value) and field in str(err.value)


@pytest.mark.parametrize("change", ["drop_input", "extra_output", "order", "regulatory_as_input"])
def test_bad_structure(change):
    d = _good()
    ps = d["proteins"]
    if change == "drop_input":
        del ps[0]
    elif change == "extra_output":
        ps.append({"id": 1, "enh": 1, "inh": 1, "type": "output"})
    elif change == "order":
        ps[2], ps[3] = ps[3], ps[2]
    else:
        ps[-1]["type"] = "input"
    with pytest.raises(InputError, match="proteins"):
        Genome.from_json(d)


def test_malformed_and_missing_files(tmp_path):
    f = tmp_path / "x.json"
    f.write_text("{not json")
    with pytest.raises(InputError, match="malformed JSON"):
        Genome.from_json(f)
    with pytest.raises(InputError, match="cannot read"):
        Genome.from_json(tmp_path / "missing.json")
    f.write_text("[1, 2]")
    with pytest.raises(InputError, match="JSON object"):
        Genome.from_json(f)


def test_cli_bad_genome_exit_code_2(tmp_path, capsys):
    from neuromod.cli import main

    f = tmp_path / "bad.json"
    f.write_text(json.dumps(_set(_good(), ("proteins", 1, "id"), 40)))
    out = tmp_path / "out"
    code = main(["train-grn", "--genome", str(f), "--obstacles", "0", "--seed", "0", "--out", str(out)])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and "proteins[1].id" in err and "Traceback" not in err
    assert not out.exists()


def test_shipped_genomes_load():
    from pathlib import Path

    files = sorted(GENOMES.glob("*.json"))
    for f in files:
        g = Genome.from_json(f)
        GRN(g).warm_up()
