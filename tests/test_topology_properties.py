"""Property tests of topology files: random valid trains derive; random damage ends in one line, never a traceback.

Valid files are drawn as connected chains of two to four gears (each neighbour
pair joined by a mesh or a shaft, at least one mesh), with random helix angles
and hands, stiffness models, damping laws, axial bodies, torques and shared
[parameters] entries. Invalid ones are fuzzed from valid ones: a line dropped,
doubled or cut, a value replaced by a wrong type, a negative or non-finite
number or an unknown name, a key renamed, the file truncated. A fuzzed file may
still be valid; either way ``modelgen derive`` must exit 0, or 2 with exactly
one line on stderr. A non-finite number in a parameter field must be refused
(it was accepted, and reported later as, say, "forces change along a rigid-body
motion"); ``teeth`` is not a parameter and is not checked by the topology reader.
"""

from __future__ import annotations

import contextlib
import io
import tempfile
from pathlib import Path

from hypothesis import HealthCheck, given, settings, strategies as st

from modelgen.cli import main

NUMBER = st.floats(min_value=0.05, max_value=5.0, allow_nan=False).map(lambda v: round(v, 4))


@st.composite
def topologies(draw) -> str:
    n = draw(st.integers(2, 4))
    gears = [f"g{i}" for i in range(n)]
    links = draw(st.lists(st.sampled_from(["mesh", "shaft"]), min_size=n - 1, max_size=n - 1))
    if "mesh" not in links:
        links[draw(st.integers(0, n - 2))] = "mesh"
    shared = draw(st.booleans())
    lines = [f'name = "random-{n}"']
    if shared:
        lines += ["[parameters]", 'k_m = { value = 5e8, unit = "N/m" }', "w = 8e-5"]
    lines += ["[damping]", f"zeta = {draw(st.floats(0, 0.2)):.4f}"]
    for g in gears:
        lines += ["[[gear]]", f'name = "{g}"', f"inertia = {draw(NUMBER) / 10}",
                  f"base_radius = {draw(NUMBER) / 20}"]
        if draw(st.booleans()):
            lines.append(f"teeth = {draw(st.integers(12, 120))}")
    helical = []
    for i, link in enumerate(links):
        a, b = gears[i], gears[i + 1]
        if link == "shaft":
            lines += ["[[shaft]]", f'name = "s{i}"', f'gears = ["{a}", "{b}"]', f"stiffness = {draw(NUMBER)}e9"]
            continue
        lines += ["[[mesh]]", f'name = "m{i}"', f'gears = ["{a}", "{b}"]',
                  'stiffness = "k_m"' if shared else f"stiffness = {draw(NUMBER)}e8",
                  'half_backlash = "w"' if shared else f"half_backlash = {draw(st.floats(0, 2e-4)):.3e}",
                  f"kappa = {draw(st.floats(0, 0.5)):.3f}"]
        if draw(st.booleans()):
            lines += [f"helix_angle_deg = {draw(st.floats(1, 30)):.2f}",
                      f'hand = "{draw(st.sampled_from(["right", "left"]))}"']
            helical.append((a, b))
        model = draw(st.sampled_from(["sine", "square"]))
        lines.append(f'stiffness_model = "{model}"')
        if model == "square":
            lines.append(f"n_fourier = {draw(st.integers(1, 3))}")
        lines.append(f'damping = "{draw(st.sampled_from(["viscous", "contact"]))}"')
    for j, (a, b) in enumerate(helical[:1]):  # an axial body under the gears of a helical mesh
        lines += ["[[axial_body]]", f'name = "z{j}"', f'gears = ["{a}"]', f"mass = {draw(NUMBER) * 10}",
                  f"stiffness = {draw(NUMBER)}e9"]
    lines += ["[[torque]]", f'gear = "{gears[0]}"', f"value = {draw(NUMBER) * 100}"]
    if draw(st.booleans()):
        lines += ["[[torque]]", f'gear = "{gears[-1]}"', f"value = {-draw(NUMBER) * 100}"]
    return "\n".join(lines) + "\n"


WRONG = ['"not-a-gear"', "-1.0", "0", "nan", "inf", "1e400", "[1, 2]", "{ a = 1 }", "true", '""', "'", "[[", "= 3"]


@st.composite
def damaged(draw) -> str:
    lines = draw(topologies()).splitlines()
    kind = draw(st.sampled_from(["drop", "double", "cut", "value", "key", "truncate", "garbage"]))
    i = draw(st.integers(0, len(lines) - 1))
    if kind == "drop":
        del lines[i]
    elif kind == "double":
        lines.insert(i, lines[i])
    elif kind == "cut":
        lines[i] = lines[i][: draw(st.integers(0, max(len(lines[i]) - 1, 0)))]
    elif kind == "value" and " = " in lines[i]:
        lines[i] = lines[i].split(" = ", 1)[0] + " = " + draw(st.sampled_from(WRONG))
    elif kind == "key" and " = " in lines[i]:
        lines[i] = draw(st.sampled_from(["nmae", "gear", "stifness", "teeth", "mass", "[x]"])) + \
            " = " + lines[i].split(" = ", 1)[1]
    elif kind == "truncate":
        return "\n".join(lines)[: draw(st.integers(0, len("\n".join(lines))))]
    else:
        lines.insert(i, draw(st.text(alphabet="[]{}=\"'#,.\\x", min_size=1, max_size=8)))
    return "\n".join(lines) + "\n"


@st.composite
def non_finite(draw) -> str:
    """A valid file with one numeric parameter field set to NaN or an infinity."""
    lines = draw(topologies()).splitlines()
    numeric = [i for i, line in enumerate(lines) if " = " in line and not line.startswith(("teeth", "n_fourier"))
               and line.split(" = ", 1)[1][:1] in "-0123456789"]
    i = draw(st.sampled_from(numeric))
    lines[i] = lines[i].split(" = ", 1)[0] + " = " + draw(st.sampled_from(["nan", "inf", "-inf", "1e400"]))
    return "\n".join(lines) + "\n"


def _derive(text: str) -> tuple[int, str]:
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "train.toml"
        path.write_text(text)
        out, err = io.StringIO(), io.StringIO()
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            code = main(["derive", str(path)])
        return code, err.getvalue()


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(topologies())
def test_random_valid_topology_files_derive(text):
    code, err = _derive(text)
    assert code == 0 and err == "", f"{err}\n--- file ---\n{text}"


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(damaged())
def test_random_damaged_topology_files_end_in_one_line(text):
    code, err = _derive(text)
    assert "Traceback" not in err and "internal error" not in err, f"{err}\n--- file ---\n{text}"
    if code != 0:
        assert code == 2, f"{err}\n--- file ---\n{text}"
        lines = err.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith("modelgen: error: "), f"{err}\n--- file ---\n{text}"


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(non_finite())
def test_a_non_finite_number_in_any_parameter_field_is_refused(text):
    code, err = _derive(text)
    lines = err.strip().splitlines()
    assert code == 2 and len(lines) == 1 and lines[0].startswith("modelgen: error: "), f"{err}\n--- file ---\n{text}"
    assert "nan" in lines[0] or "inf" in lines[0], f"the error does not name the bad value: {lines[0]}"
