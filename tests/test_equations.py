"""EQUATIONS.md against the code: every row's file, function, test and equation tag exist, every
equation tag in gaitjax names its paper, and every tag the code uses has a row. A few hand
checks at the end cover equations that no other test checks directly. No physics here.

Tags (EQUATIONS.md, "Tags"): a paper's equation is written ``<paper> eq. (N)`` (or ``eqs.``
with a range or list), paper one of RHex, RiSE, Minitaur, biped, Hansen (2016); gaitjax's own
equations carry a lettered tag such as ``(M1)``, never preceded by ``eq.``.
"""

from __future__ import annotations

import ast
import re
from pathlib import Path

import jax.numpy as jnp
import numpy as np
import pytest

ROOT = Path(__file__).resolve().parent.parent
TABLE_FILE = ROOT / "EQUATIONS.md"
PAPERS = ("RHex", "RiSE", "Minitaur", "biped", "Hansen (2016)")
_PAPER = "|".join(re.escape(p) for p in PAPERS)
#: a list of equation numbers after "eq." / "eqs.": (5), (5)-(8), (14), (15), (15) or (14)
_NUMS = r"\(\d+\)(?:\s*(?:-|,|/|or|and)\s*\(\d+\))*"
PAPER_TAG = re.compile(rf"\b({_PAPER}) eqs?\. ({_NUMS})")
LETTER_TAG = re.compile(r"\(([A-Z])(\d+)\)(?:-\(([A-Z])(\d+)\))?")
#: any "eq." / "eqs." / "Eq." followed by an opening parenthesis or a number
ANY_EQ = re.compile(r"(?i)\beqs?\.\s*\(?")
#: files outside this table's reach that still carry untagged references (path: count); the
#: count may only go down, and a file must leave the list once it is clean
KNOWN_UNTAGGED: dict[str, int] = {}


def _expand_numbers(text: str) -> set[int]:
    """{5, 6, 7, 8} from "(5)-(8)"; {14, 15} from "(14), (15)"."""
    out: set[int] = set()
    parts = re.findall(r"\((\d+)\)|(-)", text)
    prev, dash = None, False
    for num, d in parts:
        if d:
            dash = True
            continue
        n = int(num)
        if dash and prev is not None:
            out.update(range(prev, n + 1))
        out.add(n)
        prev, dash = n, False
    return out


def paper_tags(text: str) -> set[tuple[str, int]]:
    """Every (paper, equation number) the text names with a paper tag."""
    return {(m.group(1), n) for m in PAPER_TAG.finditer(text) for n in _expand_numbers(m.group(2))}


def letter_tags(text: str) -> set[str]:
    """Every gaitjax tag ("M1", "B5", ...) in the text, ranges such as (B1)-(B4) expanded."""
    out: set[str] = set()
    for m in LETTER_TAG.finditer(text):
        a, i = m.group(1), int(m.group(2))
        if m.group(3):
            assert m.group(3) == a, m.group(0)
            out.update(f"{a}{k}" for k in range(i, int(m.group(4)) + 1))
        else:
            out.add(f"{a}{i}")
    return out


def untagged(text: str) -> list[str]:
    """Lines of ``text`` with an "eq." that is not a paper tag: the paper's name missing, or a
    number that is not in parentheses, or a lettered tag written as an equation of a paper."""
    bad = []
    for line in text.splitlines():
        for m in ANY_EQ.finditer(line):
            before = line[: m.start()]
            ok = (any(before.endswith(p + " ") for p in PAPERS) and line[m.start():m.start() + 2] == "eq"
                  and re.match(r"\(\d+\)", line[m.end() - 1:]) is not None)
            if not ok:
                bad.append(line.strip())
    return bad


# ---- parsing EQUATIONS.md -----------------------------------------------------------------------
def _cells(line: str) -> list[str]:
    return [c.strip() for c in line.strip().strip("|").split("|")]


def table_rows() -> list[dict]:
    """The rows of every table of EQUATIONS.md, each as {column: cell} plus "section"."""
    rows, header, section = [], None, None
    for line in TABLE_FILE.read_text().splitlines():
        if line.startswith("#"):
            section, header = line.lstrip("#").strip(), None
        elif line.startswith("|"):
            cells = _cells(line)
            if header is None:
                header = [c.lower() for c in cells]
            elif not set("".join(cells)) <= set("-: "):
                assert len(cells) == len(header), f"EQUATIONS.md: wrong number of cells: {line}"
                rows.append(dict(zip(header, cells), section=section))
        else:
            header = None
    return rows


def _unquote(cell: str) -> str:
    return cell.replace("`", "").strip()


def _row_tag(row) -> str:
    """The tag at the start of a row's equation cell: "RiSE eqs. (9)-(10)", "(B1)-(B4)"."""
    eq = _unquote(row["equation"])
    m = re.match(rf"(?:{_PAPER}) eqs?\. {_NUMS}", eq) or LETTER_TAG.match(eq)
    assert m, f"EQUATIONS.md: equation cell does not start with a tag: {row['equation']!r}"
    return m.group(0)


def implemented_rows() -> list[dict]:
    return [r for r in table_rows() if "function" in r]


def _defs(tree) -> dict[str, ast.AST]:
    """Dotted names of every function and class, nested ones included ("clock.step")."""
    out = {}

    def walk(node, prefix):
        for child in ast.iter_child_nodes(node):
            if isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
                name = prefix + child.name
                out[name] = child
                walk(child, name + ".")
            else:
                walk(child, prefix)

    walk(tree, "")
    return out


def _source(path: str) -> str:
    p = ROOT / path
    assert p.is_file(), f"EQUATIONS.md names a missing file {path}"
    return p.read_text()


ROWS = implemented_rows()


def test_the_table_has_one_section_per_paper_and_ours():
    sections = {r["section"] for r in ROWS}
    for name in ("RHex", "RiSE", "Minitaur", "biped", "Hansen", "gaitjax"):
        assert any(name in s for s in sections), f"EQUATIONS.md has no table for {name}"
    assert len(ROWS) > 40


@pytest.mark.parametrize("row", ROWS, ids=lambda r: _unquote(r["function"]))
def test_row_names_a_real_file_function_test_and_tag(row):
    path, func = _unquote(row["file"]), _unquote(row["function"])
    src = _source(path)
    defs = _defs(ast.parse(src))
    assert func in defs, f"{path} defines no {func} (EQUATIONS.md row {row['equation']!r})"
    # the tag is named in the function's own source (its docstring or a comment beside the line)
    tag = _row_tag(row)
    node = defs[func]
    body = "\n".join(src.splitlines()[node.lineno - 1:node.end_lineno])
    if LETTER_TAG.match(tag):
        want, have = letter_tags(tag), letter_tags(body)
    else:
        want, have = paper_tags(tag), paper_tags(body)
    assert want <= have, f"{path}::{func} does not mention {sorted(want - have)} (row {row['equation']!r})"
    tests = [t.strip() for t in _unquote(row["test"]).split(",") if t.strip()]
    assert tests, f"row {row['equation']!r} names no test"
    for t in tests:
        tpath, _, tname = t.partition("::")
        assert tpath.startswith("tests/test_") and tname, f"bad test reference {t!r}"
        tdefs = _defs(ast.parse(_source(tpath)))
        assert tname in tdefs and tname.split(".")[-1].startswith("test_"), f"{tpath} has no test {tname}"


def _gaitjax_sources():
    return sorted((ROOT / "gaitjax").rglob("*.py"))


def test_every_equation_tag_in_gaitjax_names_its_paper():
    found = {}
    for p in _gaitjax_sources():
        rel = p.relative_to(ROOT).as_posix()
        bad = untagged(p.read_text())
        if bad:
            found[rel] = bad
    new = {k: v for k, v in found.items() if len(v) > KNOWN_UNTAGGED.get(k, 0)}
    assert not new, "untagged equation references (write e.g. 'RiSE eq. (7)', or a bare '(M1)' for ours): " + \
        "; ".join(f"{k}: {v}" for k, v in new.items())
    clean = sorted(k for k in KNOWN_UNTAGGED if k not in found)
    assert not clean, f"now tagged, remove from KNOWN_UNTAGGED: {clean}"


def test_every_tag_the_code_uses_has_a_row():
    """A paper equation or a lettered tag named anywhere in gaitjax is in EQUATIONS.md: in a
    table row (implemented) or in the list of equations that are named but not implemented."""
    listed_p, listed_l = set(), set()
    for r in table_rows():
        tag = _row_tag(r)
        listed_p |= paper_tags(tag)
        listed_l |= letter_tags(tag)
    used_p, used_l = {}, {}
    for p in _gaitjax_sources():
        text = p.read_text()
        for t in paper_tags(text):
            used_p.setdefault(t, p.relative_to(ROOT).as_posix())
        for t in letter_tags(text):
            used_l.setdefault(t, p.relative_to(ROOT).as_posix())
    missing = sorted(f"{paper} eq. ({n}) in {f}" for (paper, n), f in used_p.items() if (paper, n) not in listed_p)
    missing += sorted(f"({t}) in {f}" for t, f in used_l.items() if t not in listed_l)
    assert not missing, f"tags without a row in EQUATIONS.md: {missing}"


def test_the_checks_can_fail():
    """The parsers see what a stale row or an untagged line looks like."""
    assert untagged("x = 1  # eq. (7)") and untagged("Eq. (11) says") and untagged("(eq. 3)")
    assert untagged("torso flat, eq. (B5).") and untagged("the seed's eq. (1)")
    assert not untagged("x  # RiSE eq. (7)") and not untagged("RHex eqs. (5)-(8) and (M1)")
    assert not untagged("Hansen (2016) eqs. (38)-(40)")
    assert paper_tags("RHex eqs. (5)-(8)") == {("RHex", n) for n in (5, 6, 7, 8)}
    assert paper_tags("RiSE eqs. (14), (15); RiSE eq. (15) or (14)") == {("RiSE", 14), ("RiSE", 15)}
    assert letter_tags("(B1)-(B4), (M2)") == {"B1", "B2", "B3", "B4", "M2"}
    defs = _defs(ast.parse("def f():\n    def g():\n        pass\nclass C:\n    def m(self):\n        pass\n"))
    assert {"f", "f.g", "C", "C.m"} <= set(defs)


# ---- hand checks of equations no other test checks directly ---------------------------------------
def test_servo_is_a_pd_with_a_first_order_torque_lag_S1_S2():
    """(S1)-(S2): with ki = 0 and no lag, RHex eq. (1)'s PD as a torque; with a lag tau_m the
    torque moves 1 - exp(-dt / tau_m) of the way to the command per tick; saturation."""
    from gaitjax.servo import servo_init, servo_step

    p = {"kp": 10.0, "kd": 0.5, "ki": 0.0, "i_limit": 0.2, "tau": 0.0}
    q_des, qd_des = jnp.array([0.3, -0.1]), jnp.array([1.0, 0.0])
    q, qd = jnp.array([0.1, 0.0]), jnp.array([0.5, 0.2])
    _, tau = servo_step(p, servo_init(2), q_des, qd_des, q, qd, 0.01, 100.0)
    np.testing.assert_allclose(tau, 10.0 * (q_des - q) + 0.5 * (qd_des - qd), rtol=1e-6)
    lagged = dict(p, tau=0.02)
    _, tau_l = servo_step(lagged, servo_init(2), q_des, qd_des, q, qd, 0.01, 100.0)
    np.testing.assert_allclose(tau_l, (1.0 - np.exp(-0.5)) * np.asarray(tau), rtol=1e-5)
    st, _ = servo_step(dict(p, ki=3.0), servo_init(2), q_des, qd_des, q, qd, 0.5, 100.0)
    np.testing.assert_allclose(st.integral, [0.1, -0.05], rtol=1e-6)  # I' = e, clamped at 0.2 s rad
    _, tau_s = servo_step(p, servo_init(2), q_des, qd_des, q, qd, 0.01, 0.5)
    assert float(jnp.max(jnp.abs(tau_s))) == pytest.approx(0.5)


def test_f_h_integrand_sums_each_motors_excess_rhex_eq_7():
    """RHex eq. (7)'s integrand: the excess of each motor over P_th, summed; accumulated as
    int max{P - P_th, 0} dt over the window (the accumulator's e_over)."""
    from gaitjax.metrics import acc_init, acc_update, metric_params, motor_power_each
    from gaitjax.metrics.rhex import power_over_threshold
    from gaitjax.robots.base import MotorModel

    motor = MotorModel(k_t=0.5, resistance=1.0, torque_limit=10.0)
    torque, qd = jnp.array([2.0, 1.0, -1.0]), jnp.array([10.0, 1.0, 3.0])
    p_each = motor_power_each(torque, qd, motor)  # (M1): tau omega + R (tau / k_t)^2, clipped at 0
    np.testing.assert_allclose(p_each, [36.0, 5.0, 1.0], rtol=1e-6)
    assert float(power_over_threshold(p_each, 4.0)) == pytest.approx(32.0 + 1.0)
    acc = acc_init(jnp.zeros(3))
    qpos = jnp.array([0.0, 0.0, 0.3, 1.0, 0.0, 0.0, 0.0])
    for k in range(3):
        acc = acc_update(acc, t=0.1 * k, in_window=jnp.array(k > 0), before_window=jnp.array(k == 0), qpos=qpos,
                         qvel=jnp.zeros(6), torque=torque, qd=qd, motor=motor, dt=0.1, fall_height=0.1,
                         fall_tilt_cos=0.5, p_threshold=4.0)
    assert float(acc.e_over) == pytest.approx(2 * 0.1 * 33.0, rel=1e-6)  # two ticks in the window
    # P_th is a parameter of the robots that declare one
    (spec,) = metric_params(type("WithThreshold", (), {"p_threshold": 10.0}))
    assert spec.name == "cost.p_threshold" and spec.default == 10.0 and spec.unit == "W"
    assert metric_params(type("WithoutThreshold", (), {"p_threshold": None})) == ()


def test_swing_foot_L1():
    """(L1): the swing ankle leaves ``rear`` and lands on ``land`` with zero velocity, and rises
    by ``lift`` at mid-swing."""
    import jax

    from gaitjax.gaits.modules import Footing, swing_foot

    f = Footing(jnp.array([-0.05, -0.04]), jnp.array([0.0, 0.04]), jnp.array([0.05, -0.04]))
    p = {"lift": jnp.float32(0.015)}

    def at(u):
        return jax.jvp(lambda v: swing_foot(p, v, f, 0.03), (jnp.float32(u),), (jnp.float32(1.0),))

    (x0, v0), (x1, v1), (xm, _) = at(0.0), at(1.0), at(0.5)
    np.testing.assert_allclose(x0, [-0.05, -0.04, 0.03], atol=1e-7)
    np.testing.assert_allclose(x1, [0.05, -0.04, 0.03], atol=1e-7)
    np.testing.assert_allclose(xm, [0.0, -0.04, 0.045], atol=1e-7)
    np.testing.assert_allclose(v0, 0.0, atol=1e-6)
    np.testing.assert_allclose(v1, 0.0, atol=1e-6)


def test_bumps_have_the_rms_height_G1():
    """(G1): the sum of N sines of amplitude r sqrt(2/N) has RMS height r over a wide patch."""
    from gaitjax.terrain import Ground

    g = Ground([], [])
    waves = g.init(3)
    x = jnp.linspace(-20.0, 20.0, 801)
    xy = jnp.stack(jnp.meshgrid(x, x), -1).reshape(-1, 2)
    z = np.asarray(g.height(waves, xy, 0.012))
    assert float(np.sqrt(np.mean(z**2))) == pytest.approx(0.012, rel=0.05)
    assert abs(float(np.mean(z))) < 0.1 * 0.012


def test_mean_learning_rate_is_one_hansen_eq_54():
    """Hansen (2016) eq. (54): c_m = 1, the mean moves to the weighted recombination."""
    from gaitjax.optim.cmaes import default_params

    assert float(default_params(5).c_m) == 1.0
