"""A results file stays this spec's when the code has gained a parameter since it was written
(``holds_results_of``): the file lacks the new parameter's default, nothing else differs, and it
resumes; a changed default, a removed one or any other change still makes it another spec's file.
Synthetic stores, no physics."""

import json

import numpy as np
import pytest

from gaitjax.errors import UserError
from gaitjax.params import MetricSpec, ParamSet, ParamSpec
from gaitjax.store.sweep import open_store, peek
from gaitjax.sweep.spec import holds_results_of, parse_spec

BASE = (ParamSpec("ellipse.period", 0.5, unit="s", lo=0.05, hi=10.0, doc="gait period"),
        ParamSpec("servo.kp", 5.0, unit="N m/rad", lo=0.0, doc="proportional gain"))
ADDED = ParamSpec("leg.radial_k", 2500.0, unit="N/m", lo=0.0, doc="a parameter added later")


class Registry:
    def __init__(self, *specs):
        self.ps = ParamSet(specs)

    def robots(self):
        return ["minitaur"]

    def gaits(self):
        return ["ellipse"]

    def param_set(self, robot, gait):
        return self.ps


TEXT = 'name = "c"\nrobot = "minitaur"\ngait = "ellipse"\n[[axes]]\nparam = "ellipse.period"\nvalues = [0.3, 0.6, 0.9, 1.2]\n'
METRICS = (MetricSpec("cot", "1", "cost of transport"),)


def spec(*params, text=TEXT):
    return parse_spec(text, Registry(*params), path="c.toml")


def test_only_added_defaults_keep_a_file_this_specs():
    old = spec(*BASE)
    new = spec(*BASE, ADDED)
    assert old.content_hash() != new.content_hash()
    assert holds_results_of(old.content_hash(), old.content(), new)
    assert holds_results_of(new.content_hash(), None, new)  # the same hash needs no content
    assert not holds_results_of(old.content_hash(), None, new)  # unknown content: refused
    # the other way round a default is missing from the spec: a removed parameter
    assert not holds_results_of(new.content_hash(), new.content(), old)
    changed = spec(ParamSpec("ellipse.period", 0.5, unit="s", lo=0.05, hi=10.0, doc="gait period"),
                   ParamSpec("servo.kp", 6.0, unit="N m/rad", lo=0.0, doc="proportional gain"), ADDED)
    assert not holds_results_of(old.content_hash(), old.content(), changed)  # a changed default
    other = spec(*BASE, ADDED, text=TEXT.replace("1.2]", "1.5]"))
    assert not holds_results_of(old.content_hash(), old.content(), other)  # another grid


def test_a_file_written_before_a_parameter_was_added_resumes(tmp_path):
    path = tmp_path / "c.h5"
    old = spec(*BASE)
    with open_store(path, old, METRICS, {"test": "1"}) as st:
        st.write(np.array([0, 1]), {"cot": np.array([1.0, 2.0], np.float32)})
    new = spec(*BASE, ADDED)
    p = peek(path)
    assert p["spec_hash"] == old.content_hash() and p["done"] == 2
    assert holds_results_of(p["spec_hash"], p["content"], new)
    with open_store(path, new, METRICS, {"test": "1"}) as st:  # resumed, not refused
        assert st.done_mask().reshape(-1).tolist() == [True, True, False, False]
        st.write(np.array([2, 3]), {"cot": np.array([3.0, 4.0], np.float32)})
        st.finish()
    changed = spec(ParamSpec("ellipse.period", 0.5, unit="s", lo=0.05, hi=10.0, doc="gait period"),
                   ParamSpec("servo.kp", 6.0, unit="N m/rad", lo=0.0, doc="proportional gain"), ADDED)
    with pytest.raises(UserError, match="defaults.servo.kp"):
        open_store(path, changed, METRICS, {"test": "1"})
    assert json.loads(json.dumps(p["content"]))["defaults"] == {"servo.kp": 5.0}
