"""The one batched evaluator (gaitjax.batch): filling defaults, padding, chunking, halving on
out-of-memory and cleaning NaN. Most tests use a tiny pure-JAX stand-in for the MJX evaluator
(same API, compiles in a blink); one runs the real one."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from gaitjax.batch import BatchEvaluator, OutOfMemory, sanitize
from gaitjax.metrics import METRICS
from gaitjax.params import MetricSpec, ParamSet, ParamSpec
from gaitjax.rollout import rollout_keys

from conftest import BATCH, TROT

SMALL_METRICS = (MetricSpec("cot", "1", "a cost", cost=True), MetricSpec("distance", "m", "far"),
                 MetricSpec("failed", "1", "failed", kind="flag"),
                 MetricSpec("diverged", "1", "diverged", kind="flag"))


class FakeEvaluator:
    """``cot = a * b + key noise``, NaN where ``a < 0``; ``distance = b``."""

    def __init__(self):
        self.param_set = ParamSet((ParamSpec("g.a", 2.0), ParamSpec("g.b", 3.0)))
        self.metrics = SMALL_METRICS
        self.dtype = jnp.float32
        self.calls = []

        def one(p, key):
            a, b = p["g"]["a"], p["g"]["b"]
            noise = jax.random.uniform(key, (), jnp.float32)
            cot = jnp.where(a < 0, jnp.nan, a * b + noise)
            zero = jnp.zeros((), jnp.int8)
            return {"cot": cot, "distance": b, "failed": zero, "diverged": zero}

        self.batched = jax.jit(jax.vmap(one))


@pytest.fixture
def fake():
    return FakeEvaluator()


def _rows(bev, n, seed=0):
    flat = {"g.a": np.linspace(0.5, 1.5, n), "g.b": np.arange(n, dtype=float)}
    return bev.rows(flat, rollout_keys(seed, range(n)))


def test_defaults_are_filled_once_from_the_param_set(fake):
    bev = BatchEvaluator(fake)
    rows = bev.rows({"g.b": np.array([1.0, 2.0])}, rollout_keys(0, [0, 1]))
    assert rows.params["g.a"].shape == () and rows.params["g.a"] == fake.param_set["g.a"].default_number
    assert rows.params["g.b"].dtype == np.float32
    tree, keys = rows.take(np.array([1, 1, 0]))
    np.testing.assert_array_equal(tree["g"]["a"], [2.0, 2.0, 2.0])
    np.testing.assert_array_equal(tree["g"]["b"], [2.0, 2.0, 1.0])
    with pytest.raises(KeyError, match="unknown parameters"):
        bev.rows({"g.c": 1.0}, rollout_keys(0, [0]))
    with pytest.raises(ValueError, match="expected \\(2,\\)"):
        bev.rows({"g.a": np.ones(3)}, rollout_keys(0, [0, 1]))


def test_padding_and_chunking_do_not_change_a_row(fake):
    bev = BatchEvaluator(fake)
    rows = _rows(bev, 11)
    whole = bev.evaluate(rows, 11)
    by3, by8 = bev.evaluate(rows, 3), bev.evaluate(rows, 8)
    for k in whole.metrics:
        np.testing.assert_array_equal(by3.metrics[k], whole.metrics[k], err_msg=k)
        np.testing.assert_array_equal(by8.metrics[k], whole.metrics[k], err_msg=k)
    assert sorted(bev.compiled_sizes) == [3, 8, 11]  # one compile per chunk size
    assert by3.evaluated == 12 and by8.evaluated == 16  # the padding counts as evaluated
    # the keys are the rows' own: row 4 alone gives what it gave among the others
    one = bev.evaluate(bev.rows({"g.a": rows.params["g.a"][4:5], "g.b": rows.params["g.b"][4:5]},
                                rows.keys[4:5]), 3)
    assert one.metrics["cot"][0] == whole.metrics["cot"][4]


def test_a_nan_rollout_comes_out_failed_with_infinite_cost(fake):
    bev = BatchEvaluator(fake)
    flat = {"g.a": np.array([1.0, -1.0, 2.0]), "g.b": np.array([1.0, 1.0, 1.0])}
    res = bev.evaluate(bev.rows(flat, rollout_keys(0, range(3))), 2)
    np.testing.assert_array_equal(res.nan, [False, True, False])
    assert res.metrics["cot"][1] == np.inf and res.metrics["failed"][1] == 1
    assert res.metrics["diverged"][1] == 1 and res.metrics["distance"][1] == 1.0
    assert np.isfinite(res.metrics["cot"][[0, 2]]).all() and (res.metrics["failed"][[0, 2]] == 0).all()


def test_sanitize_zeroes_other_nan_floats_and_copies():
    raw = {"cot": np.array([np.nan, 1.0]), "distance": np.array([np.nan, 2.0]),
           "failed": np.array([0, 0], np.int8), "diverged": np.array([0, 0], np.int8)}
    out = sanitize(raw, METRICS)
    assert out["cot"][0] == np.inf and out["distance"][0] == 0.0 and out["failed"][0] == 1
    assert np.isnan(raw["cot"][0])  # the input is left alone


def _oom():
    return jax.errors.JaxRuntimeError("RESOURCE_EXHAUSTED: Out of memory while allocating")


def test_out_of_memory_halves_the_chunk_and_keeps_every_row(fake, monkeypatch):
    bev = BatchEvaluator(fake)
    rows = _rows(bev, 10)
    ref = bev.evaluate(rows, 4).metrics
    real = BatchEvaluator.evaluate_chunk
    sizes, splits = [], []

    def evaluate_chunk(self, rows, idx, per_device):
        sizes.append(per_device)
        if per_device > 4:
            raise _oom()
        return real(self, rows, idx, per_device)

    monkeypatch.setattr(BatchEvaluator, "evaluate_chunk", evaluate_chunk)
    chunks = list(bev.chunks(rows, 8, on_split=lambda *a: splits.append(a)))
    assert sizes == [8, 4, 4, 4] and [c.number for c in chunks] == [1, 2, 3]
    assert [len(s) for s in splits] == [3] and splits[0][:2] == (8, 4)
    assert chunks[0].evaluated == 8 + 4 and chunks[0].per_device == 4
    got = np.concatenate([c.metrics["cot"] for c in chunks])
    np.testing.assert_array_equal(got, ref["cot"])


def test_out_of_memory_at_one_rollout_is_raised(fake, monkeypatch):
    bev = BatchEvaluator(fake)
    monkeypatch.setattr(BatchEvaluator, "evaluate_chunk", lambda self, r, i, b: (_ for _ in ()).throw(_oom()))
    with pytest.raises(OutOfMemory, match="at 1 rollouts per device"):
        list(bev.chunks(_rows(bev, 3), 2))


def test_a_chunk_over_the_memory_budget_is_halved_before_it_runs(fake):
    bev = BatchEvaluator(fake)
    fp = bev.footprint(8)
    if fp is None:
        pytest.skip("this backend gives no memory analysis")
    bev.budget = fp.total_bytes - 1  # 8 per device does not fit, 4 does
    if bev.footprint(4).total_bytes > bev.budget:
        pytest.skip("the fixed part of the footprint dominates here")
    chunks = list(bev.chunks(_rows(bev, 8), 8))
    assert [c.per_device for c in chunks] == [4, 4]


def test_real_rollouts_do_not_depend_on_the_padding(evaluator):
    """Rows 0..4 of the trot, alone in a padded chunk of BATCH or among other rows: the same
    compiled shape, the same bits; and what Evaluator.evaluate gives."""
    bev = BatchEvaluator(evaluator)
    n = 5
    flat = {k: np.full(BATCH, v) for k, v in TROT.items()}
    flat["ellipse.a"] = np.linspace(0.2, 0.35, BATCH)
    keys = rollout_keys(3, range(BATCH))
    full = bev.evaluate(bev.rows(flat, keys), BATCH).metrics
    part = bev.evaluate(bev.rows({k: v[:n] for k, v in flat.items()}, keys[:n]), BATCH).metrics
    direct = evaluator.evaluate(flat, keys)
    assert list(bev.compiled_sizes) == [BATCH]
    for k in part:
        np.testing.assert_array_equal(part[k], full[k][:n], err_msg=k)
        np.testing.assert_array_equal(full[k], sanitize(direct, evaluator.metrics)[k], err_msg=k)
