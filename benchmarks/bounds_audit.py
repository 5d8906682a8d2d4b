"""How far each accuracy assertion's bound sits above the error it measures today.

    python benchmarks/bounds_audit.py tests/laws tests/mechanics [pytest args ...] \
        [--json results/test_bounds.json.gz] [--markdown results/test_bounds.md]

Runs pytest in this process (``-n 0``, the ``pytest_assertion_pass`` hook on, so the test files
are rewritten afresh in a temporary cache). At every *passing* assert it evaluates the
comparison's sides again in the asserting frame (only when every call in it is to numpy, math,
a builtin, ``pytest.approx`` or a test helper named like an error: a call that could run a
simulation again is not repeated) and records, per source line, the smallest ratio
bound / error over all the times the line passed:

- ``err < bound`` (or ``bound > err``): ratio bound / err (err > 0);
- ``a < x < b``: half the band over |x − its middle|;
- ``x == pytest.approx(y, rel, abs)``: approx's tolerance over |x − y|, element by element;
- ``np.isclose``/``np.allclose``/``math.isclose`` and ``np.testing.assert_allclose``: the
  tolerance atol + rtol |desired| over |actual − desired|.

A line with the comment ``# bound: <why>`` on it or the line above says why its bound is
loose; the table shows the reason. Exact comparisons (``==`` without approx) are not counted.
A bound at a round-off floor (bound ≤ 1e-9 for a relative error) has a large ratio by design:
the table marks ratios above 10 and the reader judges those by the quantity.
"""

from __future__ import annotations

import argparse
import ast
import gzip
import json
import math
import os
import re
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
SAFE_BUILTINS = {"abs", "max", "min", "float", "int", "len", "sum", "round", "all", "any",
                 "complex", "sorted", "zip", "range", "list", "tuple", "enumerate", "map",
                 "isinstance", "dict", "set", "reversed", "divmod", "pow"}
HELPER = re.compile(r"(rel|err|dev|diff|close|ratio|norm|mismatch|spread|scatter|worst|share)",
                    re.I)
NOT_REPEATED = re.compile(r"^(main|run|simulate|settle|measure|bond_response|bond_creep|_run|"
                          r"_scene|scene|subprocess|check_output|fit|calibrate)", re.I)
RELATIVE = re.compile(r"(- 1\)|rel_err|relative|/ *\w+\S* *- *1\b|rmsd|_pct)")
WHY = re.compile(r"#\s*bound:\s*(.*)")


def _safe_callee(obj, module_name) -> bool:
    import builtins

    if isinstance(obj, np.ufunc):
        return True
    if getattr(builtins, getattr(obj, "__name__", ""), None) is obj:
        return obj.__name__ in SAFE_BUILTINS
    owner = getattr(obj, "__self__", None)
    if isinstance(owner, (np.ndarray, np.generic, float, complex, int, dict, list, tuple)):
        return True
    mod = getattr(obj, "__module__", "") or ""
    name = getattr(obj, "__name__", "")
    if mod.split(".")[0] in ("numpy", "math", "cmath", "_pytest", "pytest", "json"):
        return True
    if NOT_REPEATED.search(name):
        return False
    if mod == module_name or HELPER.search(name):
        return True
    # closed forms and readers, numpy only: cheap to repeat
    return mod.startswith(("tibpm.analysis", "tibpm.mechanics", "tibpm.laws.arms",
                           "tibpm.laws.params", "tibpm.laws.scaling"))


def _calls_ok(node, env, module_name) -> tuple[bool, str]:
    for sub in ast.walk(node):
        if isinstance(sub, ast.Call):
            try:
                func = eval(compile(ast.Expression(sub.func), "<audit>", "eval"), env)
            except Exception as exc:   # a comprehension's own names: judged by their callee
                if isinstance(sub.func, ast.Attribute):
                    continue
                return False, f"callee not found ({exc.__class__.__name__})"
            if not _safe_callee(func, module_name):
                return False, f"calls {ast.unparse(sub.func)}"
    return True, ""


def _ev(node, env):
    return eval(compile(ast.Expression(node), "<audit>", "eval"), env)


def _num(value):
    """A float array of ``value``, or None when it is not numbers."""
    try:
        arr = np.asarray(value)
        if arr.dtype == object or arr.dtype.kind not in "fiuc":
            return None
        return np.abs(arr.astype(complex)) if arr.dtype.kind == "c" else arr.astype(float)
    except Exception:
        return None


def _ratio(err, bound):
    err, bound = float(err), float(bound)
    if not (math.isfinite(err) and math.isfinite(bound)):
        return None
    return math.inf if err <= 0 else bound / err


def _approx_classes():
    """(ApproxScalar, the approx base class) of this pytest."""
    import pytest

    scalar = type(pytest.approx(1.0))
    return scalar, getattr(pytest, "Approx", None) or scalar.__mro__[1]


def _approx_pairs(actual, approx):
    """(error, tolerance) pairs of ``actual == approx``."""
    ApproxScalar, _ = _approx_classes()

    if isinstance(approx, ApproxScalar):
        pairs = [(actual, approx.expected, approx.tolerance)]
    else:
        pairs = []
        for a, e in approx._yield_comparisons(actual):
            pairs.append((a, e, approx._approx_scalar(e).tolerance))
    out = []
    for a, e, tol in pairs:
        try:
            out.append((abs(complex(a) - complex(e)), float(tol), abs(complex(e))))
        except (TypeError, ValueError):
            pass
    return out


def _isclose_pairs(actual, desired, rtol, atol, numpy_rule=True):
    a, d = np.asarray(actual, dtype=complex), np.asarray(desired, dtype=complex)
    a, d = np.broadcast_arrays(a, d)
    err = np.abs(a - d).ravel()
    if numpy_rule:
        tol = (atol + rtol * np.abs(d)).ravel()
    else:
        tol = np.maximum(rtol * np.maximum(np.abs(a), np.abs(d)), atol).ravel()
    return list(zip(err, tol, np.abs(d).ravel()))


def _worst(pairs):
    """(ratio, err, bound, bound relative to the expected value or None) of the pair with the
    smallest bound/err; pairs (err, bound) or (err, bound, |expected|)."""
    best = None
    for pair in pairs:
        err, bound = pair[0], pair[1]
        scale = pair[2] if len(pair) > 2 else None
        r = _ratio(err, bound)
        if r is not None and (best is None or r < best[0]):
            rel = float(bound) / float(scale) if scale else None
            best = (r, float(err), float(bound), rel)
    return best


def measure(node, env, module_name):
    """[(kind, ratio, err, bound)] for the expression ``node`` (an assert's test)."""
    _, ApproxBase = _approx_classes()

    if isinstance(node, ast.BoolOp) and isinstance(node.op, ast.And):
        return [m for v in node.values for m in measure(v, env, module_name)]
    if (isinstance(node, ast.Call) and isinstance(node.func, ast.Name)
            and node.func.id in ("all", "any") and len(node.args) == 1
            and isinstance(node.args[0], (ast.GeneratorExp, ast.ListComp))
            and isinstance(node.args[0].elt, ast.Compare)):
        gen = node.args[0]
        cmp = gen.elt
        listed = ast.ListComp(elt=ast.Tuple([cmp.left, *cmp.comparators], ast.Load()),
                              generators=gen.generators)
        ast.fix_missing_locations(listed)
        ok, why = _calls_ok(listed, env, module_name)
        if not ok:
            return [("skipped", None, None, None, why)]
        rows = []
        for values in _ev(listed, env):
            rows += _compare_values(cmp.ops, list(values), ApproxBase)
        return _fold(rows)[:1] or [("none", None, None, None, None)]
    if (isinstance(node, ast.Call) and ast.unparse(node.func) in ("np.all", "numpy.all", "all")
            and len(node.args) == 1 and isinstance(node.args[0], ast.Compare)):
        node = node.args[0]                 # element by element: the worst element
    ok, why = _calls_ok(node, env, module_name)
    if not ok:
        return [("skipped", None, None, None, why)]
    if isinstance(node, ast.Compare):
        values = [_ev(node.left, env)] + [_ev(c, env) for c in node.comparators]
        rows = _fold(_compare_values(node.ops, values, ApproxBase))[:1]
        if rows and rows[0][0] == "upper":
            side = (node.comparators[0] if isinstance(node.ops[0], (ast.Lt, ast.LtE))
                    else node.left)
            kind, r, e, b, rel = rows[0]
            err_side = node.left if side is not node.left else node.comparators[0]
            if isinstance(err_side, ast.Constant) and err_side.value == 0:
                return [("none", None, None, None, None)]     # x > 0: a sign, not a bound
            if not _has_constant(side):
                kind = "compare"             # one measured value against another: no bound
            rel = rel if rel is not None else _coefficient(side)
            rows = [(kind, r, e, b, rel)]
        return rows or [("none", None, None, None, None)]
    if isinstance(node, ast.Call):
        name = ast.unparse(node.func).split(".")[-1]
        if name in ("isclose", "allclose"):
            args = [_ev(a, env) for a in node.args]
            kw = {k.arg: _ev(k.value, env) for k in node.keywords}
            is_math = ast.unparse(node.func).split(".")[0] in ("math", "cmath")
            if is_math:
                rtol, atol = kw.get("rel_tol", 1e-9), kw.get("abs_tol", 0.0)
            else:
                rtol = kw.get("rtol", args[2] if len(args) > 2 else 1e-5)
                atol = kw.get("atol", args[3] if len(args) > 3 else 1e-8)
            w = _worst(_isclose_pairs(args[0], args[1], rtol, atol, not is_math))
            return [("isclose",) + w] if w else [("none", None, None, None, None)]
    return [("none", None, None, None, None)]


def _has_constant(node) -> bool:
    """A number or an UPPER-CASE name (a module constant) in the expression ``node``."""
    return any((isinstance(n, ast.Constant) and isinstance(n.value, (int, float)))
               or (isinstance(n, ast.Name) and n.id.isupper() and len(n.id) > 1)
               for n in ast.walk(node))


def _coefficient(node):
    """c of a bound written c × scale (the bound relative to that scale), else None."""
    if isinstance(node, ast.BinOp) and isinstance(node.op, ast.Mult):
        for side in (node.left, node.right):
            if isinstance(side, ast.Constant) and isinstance(side.value, float):
                return float(side.value)
    return None


def _fold(rows):
    worst = {}
    for kind, r, e, b, rel in rows:
        if r is None:
            continue
        if kind not in worst or r < worst[kind][0]:
            worst[kind] = (r, e, b, rel)
    return [(k,) + v for k, v in worst.items()]


def _compare_values(ops, values, approx_type):
    rows = []
    if len(ops) == 1:
        op, (left, right) = ops[0], values
        if isinstance(op, ast.Eq) and isinstance(right, approx_type):
            w = _worst(_approx_pairs(left, right))
            if w:
                rows.append(("approx",) + w)
            return rows
        if isinstance(op, ast.Eq) and isinstance(left, approx_type):
            w = _worst(_approx_pairs(right, left))
            if w:
                rows.append(("approx",) + w)
            return rows
        a, b = _num(left), _num(right)
        if a is None or b is None or a.size == 0 or b.size == 0:
            return rows
        if isinstance(op, (ast.Lt, ast.LtE)):
            err, bound = float(np.max(a)), float(np.min(b))
        elif isinstance(op, (ast.Gt, ast.GtE)):
            err, bound = float(np.max(b)), float(np.min(a))
        else:
            return rows
        if err < 0 or bound <= 0:
            return rows                      # one-sided limits (x > 0, drift < 0): no error
        r = _ratio(err, bound)
        if r is not None:
            rows.append(("upper", r, err, bound, None))
        return rows
    if len(ops) == 2 and all(isinstance(o, (ast.Lt, ast.LtE)) for o in ops):
        lo, x, hi = (_num(v) for v in values)
    elif len(ops) == 2 and all(isinstance(o, (ast.Gt, ast.GtE)) for o in ops):
        hi, x, lo = (_num(v) for v in values)
    else:
        return rows
    if lo is None or x is None or hi is None:
        return rows
    mid, half = 0.5 * (lo + hi), 0.5 * (hi - lo)
    lo, x, hi = np.broadcast_arrays(lo, x, hi)
    w = _worst(zip(np.abs(x - mid).ravel(), np.broadcast_to(half, x.shape).ravel(),
                   np.broadcast_to(np.abs(mid), x.shape).ravel()))
    if w:
        rows.append(("band",) + w)
    return rows


class Audit:
    """The pytest plugin: per (file, line) the worst ratio seen."""

    def __init__(self):
        self.sites: dict = {}

    def _record(self, path, lineno, text, nodeid, rows):
        key = (path, lineno)
        site = self.sites.setdefault(key, {"file": path, "line": lineno, "assert": text,
                                           "tests": [], "calls": 0, "kind": None,
                                           "ratio": None, "err": None, "bound": None,
                                           "skipped": None, "why": _why(path, lineno)})
        site["calls"] += 1
        if nodeid not in site["tests"]:
            site["tests"].append(nodeid)
        parts = site.setdefault("parts", {})
        for idx, row in enumerate(rows):
            kind, ratio, err, bound, rel = row
            if kind == "none":
                continue
            if kind == "skipped":
                site["skipped"] = rel
                continue
            if rel is None and RELATIVE.search(text):
                rel = bound                          # err is itself a relative error
            old = parts.get(str(idx))
            if old is None or ratio < old[1]:      # the tightest call of each part
                parts[str(idx)] = (kind, ratio, err, bound, rel)
        if parts:                                   # the loosest part of a conjunction
            kind, ratio, err, bound, rel = max(parts.values(), key=lambda p: p[1])
            site.update(kind=kind, ratio=ratio, err=err, bound=bound, rel_bound=rel)

    def pytest_assertion_pass(self, item, lineno, orig, expl):
        frame = sys._getframe(1)
        target = None
        while frame is not None:
            fn = frame.f_code.co_filename
            if "/tests/" in fn and frame.f_lineno == lineno:
                target = frame
                break
            frame = frame.f_back
        if target is None:
            return
        path = os.path.relpath(target.f_code.co_filename, ROOT)
        env = dict(target.f_globals)
        env.update(target.f_locals)
        try:
            node = ast.parse(orig.strip(), mode="eval").body
            rows = measure(node, env, target.f_globals.get("__name__", ""))
        except Exception as exc:            # an expression the audit cannot re-evaluate
            rows = [("skipped", None, None, None, f"{exc.__class__.__name__}: {exc}"[:80])]
        self._record(path, lineno, " ".join(orig.split()), item.nodeid, rows)

    def wrap_allclose(self):
        real = np.testing.assert_allclose
        audit = self

        def assert_allclose(actual, desired, rtol=1e-7, atol=0, *args, **kwargs):
            real(actual, desired, rtol, atol, *args, **kwargs)
            caller = sys._getframe(1)
            fn = caller.f_code.co_filename
            if "/tests/" in fn:
                w = _worst(_isclose_pairs(actual, desired, rtol, atol))
                if w:
                    audit._record(os.path.relpath(fn, ROOT), caller.f_lineno,
                                  "assert_allclose(...)", "?", [("allclose",) + w])

        np.testing.assert_allclose = assert_allclose


_SOURCES: dict = {}


def _why(path, lineno):
    lines = _SOURCES.get(path)
    if lines is None:
        try:
            lines = _SOURCES[path] = (ROOT / path).read_text().splitlines()
        except OSError:
            return ""
    for ln in (lineno - 1, lineno - 2):
        if 0 <= ln < len(lines):
            m = WHY.search(lines[ln])
            if m:
                return m.group(1).strip()
    # a multi-line assert: its own continuation lines (brackets still open)
    depth, ln = 0, lineno - 1
    while 0 <= ln < min(lineno + 8, len(lines)):
        code = lines[ln].split("#")[0]
        depth += sum(code.count(c) for c in "([{") - sum(code.count(c) for c in ")]}")
        if ln > lineno - 1:
            m = WHY.search(lines[ln])
            if m:
                return m.group(1).strip()
        if depth <= 0 and not code.rstrip().endswith("\\"):
            break
        ln += 1
    return ""


FLOOR = 1e-8   # a relative bound at or below this is the round-off floor: not tightened


def status(site) -> str:
    """ok (ratio ≤ 10), stated (a ``# bound:`` reason), floor (a relative bound ≤ FLOOR),
    or LOOSE."""
    if site["kind"] == "compare":
        return "compare"
    if site["ratio"] <= 10:
        return "ok"
    if site["why"]:
        return "stated"
    if site["err"] == 0:
        return "exact"              # an exact result: its bound is room for round-off only
    rel = site.get("rel_bound")
    if rel is None and site["kind"] == "upper" and site["bound"] <= FLOOR:
        rel = site["bound"]         # an absolute bound this small is at round-off in SI units
    if rel is not None and rel <= FLOOR:
        return "floor"
    return "LOOSE"


def _current_asserts(path):
    """{normalised assert text: line} of the file as it is now (its rewritten form is what
    the audit saw; a text no longer there was changed since the measurement)."""
    import difflib  # noqa: F401  (used by the caller)

    try:
        tree = ast.parse((ROOT / path).read_text())
    except (OSError, SyntaxError):
        return {}
    src = (ROOT / path).read_text()
    out = {}
    for node in ast.walk(tree):
        if isinstance(node, ast.Assert):
            seg = ast.get_source_segment(src, node.test) or ""
            out.setdefault(" ".join(seg.split()), []).append(node.lineno)
    return out


def _measured_note(path, line) -> bool:
    """The line, the one above or below says what was measured: a bound set since the audit."""
    lines = _SOURCES.get(path) or (ROOT / path).read_text().splitlines()
    return any("measured" in lines[k] for k in (line, line - 1, line - 2) if 0 <= k < len(lines))


def _coverage(sites) -> list[str]:
    """A line per test folder: the files with rows, and those the audit has not run."""
    have = {s["file"] for s in sites}
    out = []
    for folder in ("laws", "mechanics", "analysis", "engine", "scenes"):
        files = sorted(p.relative_to(ROOT).as_posix()
                       for p in (ROOT / "tests" / folder).glob("test_*.py"))
        missing = [f.split("/")[-1] for f in files if f not in have]
        out.append(f"- tests/{folder}: {len(files) - len(missing)} of {len(files)} files"
                   + (f"; not run: {', '.join(missing)}" if missing else ""))
    return out


def _now(site, cache):
    """(status now, the assert's text now, its line now) for a measured site: measured
    rows whose assert text is gone were changed after the measurement (tightened, or the
    test says why)."""
    import difflib

    asserts = cache.setdefault(site["file"], _current_asserts(site["file"]))
    text = site["assert"].split(" # ")[0].strip()
    near = 20                       # lines an assert may have moved since the measurement

    def settled(line, now_text):
        why = _why(site["file"], line)
        st = status(dict(site, why=why))
        if st in ("LOOSE", "floor", "exact") and _measured_note(site["file"], line) \
                and not why:
            st = "tightened"
        return st, now_text, line

    if text.startswith("assert_allclose"):
        return settled(site["line"], "")
    lines = [ln for ln in asserts.get(text, []) if abs(ln - site["line"]) <= near]
    if lines:
        return settled(min(lines, key=lambda ln: abs(ln - site["line"])), "")
    nearby = [t for t, lns in asserts.items() if any(abs(ln - site["line"]) <= near for ln in lns)]
    close = difflib.get_close_matches(text, nearby, n=1, cutoff=0.6)
    if not close:
        return "changed", "", site["line"]
    line = min(asserts[close[0]], key=lambda ln: abs(ln - site["line"]))
    why = _why(site["file"], line)
    return ("stated" if why and site["ratio"] > 10 else "tightened"), close[0], line


def markdown(sites, command, commit):
    sign = re.compile(r"[><]=? *0(\.0)?\b(?![.\de])|\b0(\.0)? *[<>]=?")
    rows = sorted((s for s in sites if s["ratio"] is not None
                   and not (s["err"] == 0 and s["kind"] == "upper" and sign.search(s["assert"]))),
                  key=lambda s: (s["file"], s["line"]))
    cache = {}
    for s in rows:
        s["status_measured"] = status(s)
        s["status"], s["now"], s["line_now"] = _now(s, cache)
    counts = {k: sum(s["status"] == k for s in rows)
              for k in ("ok", "stated", "floor", "exact", "compare", "tightened", "changed",
                        "LOOSE")}
    before = sum(s["status_measured"] == "LOOSE" for s in rows)
    skipped = sum(1 for s in sites if s["ratio"] is None and s.get("skipped"))
    out = ["# Test bounds against the errors they measure", "",
           "Regenerate (runs the named test files once, -n 0, and rewrites this page):", "",
           f"    {command}", "",
           f"Page written at commit {commit}; each file's rows as its last audit measured them "
           "(the store keeps a file's rows until the file is audited again: a bound tightened "
           "since is a *tightened* row). Each row is one assert line of a test that compares "
           "numbers: the error it measured (the worst over its parameters and loops: "
           "the smallest bound/error), its bound, the ratio bound/error, and its status: *ok* "
           "(ratio ≤ 10), *stated* (the test says why its bound is looser, in a `# bound:` "
           "comment, quoted in the last column), *floor* (a relative bound of "
           f"{FLOOR:g} or less: the round-off floor, bit-level differences between machines "
           "and summation orders, not tightened), *compare* (one measured value against another, "
           "no constant bound: e.g. a fit better than another), *LOOSE* (none of these). Exact comparisons "
           "(`==` without approx) are not rows. The audit repeats an assert's comparison in "
           "its frame only when every call in it is cheap (numpy, math, approx, the test "
           "module's helpers, tibpm's closed forms and readers): asserts that would run a "
           "simulation or the CLI again are counted as skipped. `kind`: upper (err < bound), "
           "band (a < x < b, error from the middle), approx / isclose / allclose "
           "(tolerance over |actual − expected|).", "",
           f"{len(rows)} rows; at the measurement {before} were LOOSE. Now: {counts['ok']} ok, "
           f"{counts['stated']} stated, {counts['floor']} floor, {counts['exact']} exact (error "
           f"0: the bound is room for round-off), {counts['compare']} compare, "
           f"{counts['tightened']} tightened (the bound changed after the measurement: the "
           f"assert as it is now is quoted, with the error measured in its comment), "
           f"{counts['LOOSE']} LOOSE; {skipped} assert lines not "
           "repeated (they call a simulation or the CLI).", "",
           "Coverage (files with rows; the slow tests, skipped without TIBPM_SLOW=1, have "
           "none):", "", *_coverage(sites), "",
           "Columns: the test line now and its assert (as it is now: for a *tightened* row the "
           "new bound), the error measured, the bound and the ratio at the measurement, the "
           "status now.", "",
           "| test line | assert | kind | error | bound | ratio | status | why |",
           "|---|---|---|---|---|---|---|---|"]
    for s in rows:
        text = (s["now"] or s["assert"]).replace("|", "\\|")
        text = text if len(text) <= 90 else text[:87] + "…"
        ratio = "exact" if not math.isfinite(s["ratio"]) else f"{s['ratio']:.3g}"
        why = _why(s["file"], s["line_now"]).replace("|", "\\|")
        out.append(f"| `{s['file']}:{s['line_now']}` | `{text}` | {s['kind']} | {s['err']:.3g} | "
                   f"{s['bound']:.3g} | {ratio} | {s['status']} | {why} |")
    return "\n".join(out) + "\n"


#: the command that audits every test file the page covers
FULL_COMMAND = ("python benchmarks/bounds_audit.py --json results/test_bounds.json.gz --markdown "
                "results/test_bounds.md tests/laws tests/mechanics tests/analysis tests/engine "
                "tests/scenes")


def main(argv=None):
    import pytest

    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--json", type=Path, help="write the sites, gzipped JSON (or merge into this file)")
    ap.add_argument("--markdown", type=Path, help="write the results page from --json")
    ap.add_argument("--command", default=FULL_COMMAND, help="the regenerate command for the page")
    args, rest = ap.parse_known_args(argv)
    audit = Audit()
    if rest:
        audit.wrap_allclose()
        cache = tempfile.mkdtemp(prefix="bounds_audit_")
        os.environ["PYTHONPYCACHEPREFIX"] = cache   # test files rewritten afresh, hook in
        sys.pycache_prefix = cache
        code = pytest.main(["-n", "0", "-q", "-p", "no:cacheprovider",
                            "-o", "enable_assertion_pass_hook=true", *rest], plugins=[audit])
        print(f"pytest exit {code}; {len(audit.sites)} assert lines")
    sites = {}
    if args.json and args.json.exists():
        sites = {(s["file"], s["line"]): s for s in json.loads(gzip.decompress(args.json.read_bytes()))}
    rerun = {s["file"] for s in audit.sites.values()}     # a file run again replaces its rows
    sites = {k: v for k, v in sites.items() if v["file"] not in rerun}
    sites.update(audit.sites)
    if args.json:
        text = json.dumps(sorted(sites.values(), key=lambda s: (s["file"], s["line"])),
                          separators=(",", ":"), default=float)
        args.json.write_bytes(gzip.compress(text.encode(), mtime=0))
    if args.markdown:
        import subprocess

        commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT,
                                capture_output=True, text=True).stdout.strip()
        args.markdown.write_text(markdown(list(sites.values()), args.command, commit))
    for s in sorted(audit.sites.values(), key=lambda s: -(s["ratio"] or 0)):
        if s["ratio"] is not None and status(s) == "LOOSE":
            print(f"{s['ratio']:10.3g}  {s['err']:.3g} <= {s['bound']:.3g}  "
                  f"{s['file']}:{s['line']}  {s['assert'][:60]}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
