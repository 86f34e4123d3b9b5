"""Fuzzing the file readers: scenario files, sweep specs, study specs, layout files and SSP
packages, mutated.

Each case is a valid document changed by one or more structured mutations (a number made NaN,
infinite, huge or negative, a value of the wrong type, a key dropped or repeated, a table
nested deeply, a name made a path) or by random bytes.  Every reader must either accept the
case or refuse it with one line (a ``UserError``): no other exception, no hang (each case has a
deadline), nothing written anywhere.  ``FUZZ_CASES`` (default 3000) sets how many cases run in
all; ``make fuzz`` runs many more.
"""
from __future__ import annotations

import io
import os
import random
import re
import signal
import zipfile
from pathlib import Path

import pytest

from pneumaroll.errors import UserError

CASES = int(os.environ.get("FUZZ_CASES", "3000"))
SEED = int(os.environ.get("FUZZ_SEED", "20"))
CASE_DEADLINE_S = 10
SHARES = {"scenario": 0.36, "sweep": 0.12, "study": 0.08, "layout": 0.12, "ssp": 0.32}

NUMBERS = ["nan", "inf", "-inf", "1e300", "-1e300", "-5", "0", "1e-320",
           "99999999999999999999999", "-0.0", "3.5"]
VALUES = NUMBERS + ['"x"', '"1 kg**9**9**9"', '"1 m**99"', '"3 psi"', '"nan s"', "true", "[]",
                    "{}", "[1, [2, [3]]]", '"/etc/passwd"', '"../../x"', '"\\u0000"',
                    '{type = "sine"}', '"' + "a" * 300 + '"']
NUMBER = re.compile(r"(?<![\w.\"])-?\d+(?:\.\d+)?(?:e-?\d+)?(?![\w.\"])")


class Hang(Exception):
    pass


def _deadline(signum, frame):
    raise Hang(f"a case took more than {CASE_DEADLINE_S} s")


def _mutate_text(rng, text):
    """One structured mutation of a TOML or XML text."""
    lines = text.splitlines()
    kind = rng.randrange(9)
    if kind == 0 and NUMBER.search(text):  # a number replaced
        spots = list(NUMBER.finditer(text))
        m = rng.choice(spots)
        return text[:m.start()] + rng.choice(VALUES if text.lstrip()[:1] != "<" else NUMBERS
                                             + ["NaN", "INF", "fast", ""]) + text[m.end():]
    if kind == 1 and lines:  # a value replaced
        i = rng.randrange(len(lines))
        if "=" in lines[i]:
            key = lines[i].split("=", 1)[0]
            lines[i] = f"{key}= {rng.choice(VALUES)}"
        return "\n".join(lines)
    if kind == 2 and lines:  # a line dropped
        del lines[rng.randrange(len(lines))]
        return "\n".join(lines)
    if kind == 3 and lines:  # a line repeated
        i = rng.randrange(len(lines))
        lines.insert(i, lines[i])
        return "\n".join(lines)
    if kind == 4:  # deep nesting appended
        depth = rng.choice([10, 40, 2000])
        return text + f"\ndeep = {'[' * depth}{']' * depth}\n"
    if kind == 5 and text:  # bytes flipped
        data = bytearray(_encode(text))
        for _ in range(rng.randrange(1, 6)):
            data[rng.randrange(len(data))] = rng.randrange(256)
        return data.decode("utf-8", "surrogateescape")
    if kind == 6:  # truncated
        return text[:rng.randrange(len(text) + 1)]
    if kind == 7:  # a name made a path or absurd
        return re.sub(r'name="[^"]*"', lambda m: f'name="{rng.choice(["/tmp/x", "../up", "", "a" * 300, "CON", "a&#9;b"])}"', text, count=1) \
            if 'name="' in text else text.replace('name = "', 'name = "../', 1)
    return "".join(chr(rng.randrange(32, 127)) if rng.random() < 0.02 else c for c in text)


def _mutated(rng, text):
    for _ in range(rng.choice([1, 1, 2, 3])):
        text = _mutate_text(rng, text)
    return text


def _encode(text):
    return text.encode("utf-8", "surrogateescape")


def _refused_in_one_line(call, case):
    """``call()``: accepted, or refused with a one-line UserError; anything else fails."""
    signal.signal(signal.SIGALRM, _deadline)
    signal.alarm(CASE_DEADLINE_S)
    try:
        call()
    except UserError as exc:
        assert "\n" not in str(exc).strip(), (case, str(exc))
    except Hang:
        pytest.fail(f"hang: {case!r}")
    except Exception as exc:  # noqa: BLE001 - exactly what the fuzz looks for
        pytest.fail(f"{type(exc).__name__}: {exc} on {case!r}")
    finally:
        signal.alarm(0)


def _files(folder):
    return sorted(str(p.relative_to(folder)) for p in Path(folder).rglob("*"))


@pytest.fixture
def sandbox(tmp_path, monkeypatch):
    import tempfile
    (tmp_path / "tmp").mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path / "tmp"))
    monkeypatch.chdir(tmp_path)
    (tmp_path / "table.csv").write_text("time,a_y\n0,0\n1,1.5\n2,-1\n")
    return tmp_path


def _n(kind):
    return max(1, int(CASES * SHARES[kind]))


# ------------------------------------------------------------------ scenario files
def _scenario_seeds():
    from pneumaroll.orchestrator.inputs.scenarios import BUILTIN_DIR
    seeds = [p.read_text() for p in sorted(Path(BUILTIN_DIR).glob("*.toml"))]
    seeds.append('name = "tab"\nstop_time = 2\n[inputs.a_y]\ntype = "table"\nfile = "table.csv"\n'
                 'column = "a_y"\nscale = "0.1 g"\n[inputs.z_r_ml]\ntype = "sum"\nterms = '
                 '[{type = "constant", value = "1 in"}, {type = "half-sine", height = 0.01, '
                 't_start = 0.5, duration = 0.1}]\n')
    return seeds


def _fuzz_file(sandbox, rng, seeds, name, count, read, garbage):
    """``count`` cases of the file ``name`` in ``sandbox``: a mutated seed document, or (one
    case in twenty) ``garbage`` random bytes; ``read(path)`` accepts it or refuses it in one
    line, and nothing but the file is left in the sandbox."""
    before = _files(sandbox)
    path = sandbox / name
    for _ in range(count):
        text = _mutated(rng, rng.choice(seeds))
        data = _encode(text) if rng.random() > 0.05 else bytes(rng.randrange(256) for _ in range(garbage))
        path.write_bytes(data)
        _refused_in_one_line(lambda: read(path), data[:400])
    assert _files(sandbox) == sorted(before + [name])


def test_fuzz_scenario_files(sandbox):
    from pneumaroll.orchestrator.inputs.scenarios import load_file
    _fuzz_file(sandbox, random.Random(SEED), _scenario_seeds(), "case.toml", _n("scenario"),
               load_file, garbage=200)


# ------------------------------------------------------------------ sweep specs
SWEEP = '''scenario = "static"
layouts = ["oe", "balanced"]
stop_time = 0.5
step = 0.01
time_limit = 60
figures = ["peak_roll_deg"]
[fixed]
"truck.r_phi" = 1.1
[parameters]
"pneumatics.hose_diameter" = [0.006, 0.008]
"truck.m" = {start = 12000, stop = 13000, num = 3}
[[cases]]
"pneumatics.dead_band" = "5 mm"
[random]
n = 4
seed = 3
[random.parameters]
"truck.c_f" = {min = 10000, max = 20000}
'''


def test_fuzz_sweep_specs(sandbox):
    from pneumaroll.orchestrator.sweep.spec import load_spec
    rng = random.Random(SEED + 1)
    before = _files(sandbox)
    path = sandbox / "spec.toml"
    for i in range(_n("sweep")):
        text = _mutated(rng, SWEEP)
        path.write_bytes(_encode(text))
        _refused_in_one_line(lambda: load_spec(path, max_cases=1000), text[:400])
    assert _files(sandbox) == sorted(before + ["spec.toml"])


# ------------------------------------------------------------------ study specs
STUDY = '''description = "fuzzed"
scenarios = ["static"]
layouts = ["balanced"]
stop_time = 0.5
step = 0.01
time_limit = 60
seed = 3
[fixed]
"truck.k_aux_roll" = 0.0
[parameters]
"pneumatics.hose_diameter" = {min = "6 mm", max = "12.7 mm"}
"truck.r_phi" = {min = 0.75, max = 1.3}
[[objectives]]
figure = "peak_roll_deg"
sense = "min"
[[objectives]]
figure = "air_used_kg"
[[constraints]]
figure = "final_roll_deg"
max = 0.5
[optimize]
population = 12
generations = 6
[sensitivity]
method = "sobol"
samples = 16
resamples = 100
figures = ["peak_roll_deg"]
'''


def test_fuzz_study_specs(sandbox):
    """Study specs (optimize and sensitivity): accepted with every size within its bound, or
    one line; never an allocation of the size a mutation asks for."""
    from pneumaroll.orchestrator.design.spec import load_spec, require_optimize, require_sensitivity
    rng = random.Random(SEED + 3)
    before = _files(sandbox)
    path = sandbox / "study.toml"
    for i in range(_n("study")):
        text = _mutated(rng, STUDY) if rng.random() > 0.05 else "".join(
            chr(rng.randrange(1, 0x3000)) for _ in range(300))
        path.write_bytes(_encode(text))

        def read():
            spec = load_spec(path)
            require_optimize(spec)
            require_sensitivity(spec)
        _refused_in_one_line(read, text[:400])
    assert _files(sandbox) == sorted(before + ["study.toml"])


# ------------------------------------------------------------------ layout files
def _layout_seeds():
    from pneumaroll.layout import BUILTIN_DIR
    examples = Path(__file__).resolve().parent.parent / "examples" / "layouts"
    return [p.read_text() for p in sorted([*Path(BUILTIN_DIR).glob("*.toml"),
                                           *examples.glob("*.toml")])]


def test_fuzz_layout_files(sandbox):
    """Layout files: read (and checked against their parameters) or one line."""
    from pneumaroll.orchestrator.inputs.layout_files import read_layout
    _fuzz_file(sandbox, random.Random(SEED + 4), _layout_seeds(), "layout.toml", _n("layout"),
               read_layout, garbage=300)


# ------------------------------------------------------------------ SSP packages
def _ssd_seed():
    from test_untrusted import _ssd
    return _ssd(extra='''
  <ssd:Component name="logger" type="application/x-fmu-sharedlibrary" source="resources/t.fmu">
   <ssd:ParameterBindings><ssd:ParameterBinding source="resources/p.ssv"/></ssd:ParameterBindings>
  </ssd:Component>''')


SSV = '''<?xml version="1.0" encoding="UTF-8"?>
<ssv:ParameterSet xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues"
    version="1.0" name="set"><ssv:Parameters>
 <ssv:Parameter name="r_phi"><ssv:Real value="1.2"/></ssv:Parameter>
 <ssv:Parameter name="a_y"><ssv:Real value="-1.5"/></ssv:Parameter>
</ssv:Parameters></ssv:ParameterSet>'''


def _package_bytes(rng, ssd, ssv):
    members = [("SystemStructure.ssd", _encode(ssd)), ("resources/p.ssv", _encode(ssv)),
               ("resources/t.fmu", b"PK\x05\x06" + bytes(18)), ("resources/p.fmu", b"x")]
    roll = rng.random()
    if roll < 0.05:
        members.append(("../escape.fmu", b"x"))
    elif roll < 0.10:
        members.append((members[0][0], b"<again/>"))
    elif roll < 0.13:
        members.append(("/abs/path", b"x"))
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w", zipfile.ZIP_DEFLATED) as archive:
        for name, data in members:
            with pytest.warns(UserWarning) if name == members[0][0] and data == b"<again/>" \
                    else _nothing():
                archive.writestr(name, data)
    data = buffer.getvalue()
    if rng.random() < 0.1:  # the archive itself damaged
        data = bytearray(data)
        for _ in range(rng.randrange(1, 20)):
            data[rng.randrange(len(data))] = rng.randrange(256)
        data = bytes(data[:rng.randrange(len(data) + 1)] if rng.random() < 0.3 else data)
    return data


class _nothing:
    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return False


def test_fuzz_ssp_packages(sandbox):
    from pneumaroll.orchestrator.ssp.package import coupling_roles, read_package
    from pneumaroll.orchestrator.ssp.execute import package_scenario
    rng = random.Random(SEED + 2)
    ssd = _ssd_seed()
    before = _files(sandbox)
    path = sandbox / "case.ssp"

    def read():
        package_scenario(coupling_roles(read_package(path)))
    for i in range(_n("ssp")):
        what = rng.random()
        mutated_ssd = _mutated(rng, ssd) if what < 0.7 else ssd
        mutated_ssv = _mutated(rng, SSV) if what >= 0.6 else SSV
        path.write_bytes(_package_bytes(rng, mutated_ssd, mutated_ssv))
        _refused_in_one_line(read, (mutated_ssd[-300:], mutated_ssv[-200:]))
    assert _files(sandbox) == sorted(before + ["case.ssp"])
    assert _files(sandbox / "tmp") == []
