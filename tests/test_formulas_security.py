"""Formula text from a spec is data: parsing it runs no code, cannot hang, and every refusal is a clean
FormulaError naming the leaf, the field and the offending part (through the API and the real CLI)."""

import re
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

from fabgen.fabric.formulas import MAX_DEPTH, MAX_LENGTH, FormulaError, parse
from fabgen.spec import SPECS_DIR

#: bound per payload, only to catch a hang (a clean refusal takes milliseconds)
HANG_S = 2.0

# (payload, fragment of the expected message); {target} is a file path no payload may create
PAYLOADS = [
    ("__import__('os').system('touch {target}') or -k_geo_col/x**beta_geo_col*xdot**2", "boolean operator"),
    ("__import__('os').system('touch {target}')", re.escape("call of \"__import__('os').system\"")),
    ("__import__('os')", "function '__import__' is not allowed"),
    ("open('{target}', 'w')", "function 'open' is not allowed"),
    ("exec('1')", "function 'exec' is not allowed"),
    ("exec(\"open('{target}', 'w')\")", "function 'exec' is not allowed"),
    ("getattr(x, 'y')", "function 'getattr' is not allowed"),
    ("cos(x) * xdot**2", "function 'cos' is not allowed"),
    ("().__class__.__base__.__subclasses__()", re.escape("call of '().__class__.__base__.__subclasses__'")),
    ("x.__globals__", "attribute access is not allowed: 'x.__globals__'"),
    ("(lambda: 1)()", "call of 'lambda: 1'"),
    ("lambda: 0", "lambda is not allowed"),
    ('f"{x}"', "f-string is not allowed"),
    ("'x'", "string \"'x'\""),
    ("b'x'", "bytes"),
    ("1j * x", "complex number '1j'"),
    ("True * x", "constant 'True'"),
    ("x if xdot else 1", "conditional expression is not allowed"),
    ("[x][0]", "subscript is not allowed"),
    ("x < 1", "comparison is not allowed"),
    ("x and xdot", "boolean operator is not allowed"),
    ("(k := 1)", r"assignment expression \(:=\) is not allowed"),
    ("[i for i in (x,)]", "comprehension is not allowed"),
    ("exp(*(x,))", "starred arguments are not allowed"),
    ("exp(x=1)", "keyword arguments are not allowed"),
    ("Max(x)", "Max takes 2 to 8 argument"),
    ("Max(" + ", ".join(f"{k}*x" for k in range(1, 10)) + ")", "Max takes 2 to 8 argument"),
    ("1e-400*x*xdot**2", "smaller than 1e-300 in magnitude"),
    ("1e-301*x*xdot**2", "smaller than 1e-300 in magnitude"),
    ("exp", "function 'exp' must be called"),
    ("pi * x", "name 'pi' is not allowed.*allowed: x, xdot, m_base"),
    ("x ^ 2", r"operator '\^' is not allowed.*write powers as a\*\*b"),
    ("x // 2", "operator '//' is not allowed"),
    ("9**9**9*0 - xdot**2", r"exponent of '9\*\*9\*\*9' \(column 1\) is 3.87e\+08; the limit is \+-100"),
    ("9**9**9", "exponent of"),
    ("10**400", "exponent of '10\\*\\*400' .* is 400"),
    ("x**(9**99)", "exponent of 'x\\*\\*\\(9\\*\\*99\\)' .* is 2.95e\\+94"),
    ("10000000000000000 * x", "integer literal '10000000000000000'"),
    ("1e400 * x", "number '1e400' .* is larger than 1e\\+300"),
    ("1e300 * 1e300 * x", "constant part '1e300 \\* 1e300' .* larger than 1e\\+300"),
    ("exp(exp(exp(10)))", "constant part 'exp\\(exp\\(10\\)\\)' .* larger than"),
    ("((1 + 2**-50)**100)**100", "would build an exact number of about 5100 bits"),
    ("1 / (2 - 2) * x", "division by zero in '1 / \\(2 - 2\\)'"),
    ("log(-1) * x", "outside the domain of log"),
    ("sqrt(-Abs(x)) * xdot**2", "is not a finite real expression"),
    ("Max(sqrt(-2*Max(8.75, xdot)), 1)", "is not a finite real expression"),
    ("x" * 100_000, f"is 100000 characters long; the limit is {MAX_LENGTH}"),
    ("(" * 1000 + "x" + ")" * 1000, "is 2001 characters long"),
    ("(" * 300 + "x" + ")" * 300, "does not parse: too many nested parentheses"),
    ("(x," * 200 + "x" + ")" * 200, "does not parse: nested too deeply"),
    ("-" * 1500 + "x", f"nests deeper than {MAX_DEPTH} levels"),
    ("x" + "**x" * 600, f"nests deeper than {MAX_DEPTH} levels"),
    ("-k_geo_col * (xdot**2", "does not parse: '\\(' was never closed at column 14"),
]


@pytest.mark.parametrize("payload,message", PAYLOADS, ids=[f"{i}" for i in range(len(PAYLOADS))])
def test_payload_is_refused_fast_and_runs_nothing(payload, message, tmp_path, monkeypatch):
    work, target = tmp_path / "cwd", tmp_path / "pwned"
    work.mkdir()
    monkeypatch.chdir(work)
    text = payload.replace("{target}", str(target))
    t0 = time.perf_counter()
    with pytest.raises(FormulaError, match=rf"^leaf 'obstacles': geometry formula.*{message}") as e:
        parse(text, leaf="obstacles", what="geometry")
    assert time.perf_counter() - t0 < HANG_S
    assert "Traceback" not in str(e.value) and len(str(e.value)) < 1000
    assert not target.exists() and list(work.iterdir()) == []


def test_field_and_leaf_are_named():
    with pytest.raises(FormulaError, match=r"^leaf 'self_collision': energy formula: function 'open'"):
        parse("open('f')", leaf="self_collision", what="energy")
    with pytest.raises(FormulaError, match=r"expected a string, got int"):
        parse(3, leaf="obstacles", what="geometry")


def _spec_with(tmp_path: Path, field: str, formula: str) -> Path:
    d = yaml.safe_load((SPECS_DIR / "panda.yaml").read_text())
    d["formulas"] = {"obstacles": {field: formula}}
    spec = tmp_path / "spec" / "evil.yaml"
    spec.parent.mkdir()
    spec.write_text(yaml.safe_dump(d))
    return spec


CLI_PAYLOADS = [
    ("geometry", "__import__('os').system('touch {target}') or -k_geo_col/x**beta_geo_col*xdot**2", "boolean operator"),
    ("geometry", "9**9**9*0 - xdot**2", "exponent of '9\\*\\*9\\*\\*9'"),
    ("geometry", "().__class__.__base__.__subclasses__()", "call of"),
    ("energy", "open('{target}', 'w') or xdot**2", "boolean operator"),
    ("energy", "exec(\"open('{target}', 'w')\")", "function 'exec' is not allowed"),
]


@pytest.mark.parametrize("field,payload,message", CLI_PAYLOADS, ids=[f"{i}" for i in range(len(CLI_PAYLOADS))])
def test_cli_check_refuses_payload_spec(field, payload, message, tmp_path):
    target = tmp_path / "pwned"
    spec = _spec_with(tmp_path, field, payload.replace("{target}", str(target)))
    work = tmp_path / "cwd"
    work.mkdir()
    p = subprocess.run([sys.executable, "-m", "fabgen.cli", "check", str(spec)], cwd=work, capture_output=True,
                       text=True, timeout=120)
    assert p.returncode == 2, p.stderr
    assert "Traceback" not in p.stderr
    assert p.stderr.startswith(f"fabgen check: error: leaf 'obstacles': {field} formula")
    assert re.search(message, p.stderr), p.stderr
    assert not target.exists() and list(work.iterdir()) == []


def test_long_max_min_chains_parse_fast():
    """Max/Min are built unevaluated: sympy would flatten a nested chain into one call and compare every pair
    of its ~120 arguments (95 s for this 1930-character formula)."""
    terms = [f"sqrt({p})*x" for p in (2, 3, 5, 7, 11, 13, 17, 19, 23, 29, 31, 37, 41, 43, 47, 53)]
    text, k = "x", 0
    while len(text) < MAX_LENGTH - 120:
        text = f"Max({text}, " + ", ".join(terms[(k + j) % len(terms)] + f"*{k + j + 1}" for j in range(7)) + ")"
        k += 7
    t0 = time.perf_counter()
    expr = parse(text, leaf="obstacles", what="geometry")
    assert time.perf_counter() - t0 < HANG_S
    assert expr.subs("x", 1.0) > 0
