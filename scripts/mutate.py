"""Mutation check of the model's tests: inject physics bugs one at a time, see which are caught.

Each mutant is a textual substitution in one file of ``scalejam_core`` (or of ``app``, for a
path starting ``app/``), applied to a copy of both packages in a temporary folder (the repository
is never touched). The model tests (or the mutant's own ``tests``) are then run against the
copy (``python -m pytest -x -q`` from the temporary folder, so that its packages are the ones
imported, with ``NUMBA_CACHE_DIR`` in the same folder so the real kernel cache is not
polluted). A mutant is *caught* when the tests fail, *survives* when they
pass. The table and the share caught are printed at the end.

    python scripts/mutate.py                # every mutant (about 10 minutes on 2 cores)
    python scripts/mutate.py --list         # the mutants, without running anything
    python scripts/mutate.py secant-x1.1 stribeck-exponent-1   # some of them
    python scripts/mutate.py --jobs 2       # two at a time
    python scripts/mutate.py $(python scripts/mutate.py --list | awk '$2 == "surface" {print $1}')
                                            # the layer around the kernel (issue 21)

Survivors are listed in ``EQUIVALENT`` with the reason when they cannot change any result (an
equivalent mutant); every other survivor is a gap in the tests and should get a test.
"""

from __future__ import annotations

import argparse
import concurrent.futures
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "scalejam_core"

# The model tests: fast, and between them every physics path (CI profile not needed here).
TESTS = [
    "tests/test_pinned_cycles.py",
    "tests/test_limiting_cases.py",
    "tests/test_model_invariants.py",
    "tests/test_spring.py",
    "tests/test_friction_bound.py",
    "tests/test_presets.py",
    "tests/test_claims.py",
    "tests/test_properties.py",
]


@dataclass(frozen=True)
class Mutant:
    name: str
    area: str  # tension, bending, friction, kinematics, metrics, options, pressure, ...
    file: str  # path inside scalejam_core/, or app/... for the explorer's package
    old: str  # must occur exactly once in the file
    new: str
    what: str
    tests: tuple[str, ...] = ()  # the test files that must catch it (default: TESTS)


# The fit's statistics are caught by the fit's own tests, not by the model tests.
FIT_TESTS = ("tests/test_fit_calibration.py",)

K, S, F, E, P = "_kernel.py", "spring.py", "friction.py", "_engine.py", "protocols.py"
# The layer around the kernel: units, round trips, compare, validate (issue 21).
SURFACE = ("tests/test_surface_units.py", "tests/test_roundtrip.py",
           "tests/test_validate_thresholds.py")

MUTANTS: tuple[Mutant, ...] = (
    # --- the five survivors of the issue, and the three the antagonistic pin used to hide ----
    Mutant("secant-x1.1", "metrics", K, "metrics[r, M_K_SEC] = k_sec if",
           "metrics[r, M_K_SEC] = 1.1 * k_sec if", "secant stiffness 10% high"),
    Mutant("literal-stick-plus-2fcb", "options", K, "f_s_limit - 2.0 * cb * f_t",
           "f_s_limit + 2.0 * cb * f_t", "literal law: stick limit raised by 2 f_Cb"),
    Mutant("stribeck-exponent-1", "friction", F, "math.exp(-r * r)", "math.exp(-r)",
           "Stribeck exponent 1 instead of 2"),
    Mutant("break-x-one-early", "metrics", K, "metrics[r, M_BREAK_X] = xn",
           "metrics[r, M_BREAK_X] = x[n - 1]", "break displacement recorded one sample early"),
    Mutant("break-f-one-early", "metrics", K, "metrics[r, M_BREAK_F] = f_total",
           "metrics[r, M_BREAK_F] = f_prev[r]", "break force recorded one sample early"),
    Mutant("module-kB-x0.9", "bending", E, 'c[K.C_K_B] = v("k_B") *',
           'c[K.C_K_B] = 0.9 * v("k_B") *', "module stiffness k_B 10% low"),
    Mutant("bending-scale-force-x1.05", "bending", K, "f_sc = big_q * arm_inv",
           "f_sc = big_q * arm_inv * (1.05 if case == BENDING else 1.0)",
           "bending scale force 5% high"),
    Mutant("bending-ke-x0.9", "bending", S, "lever, k_element, k_spring = r_eff, k_t_sc, k_bend",
           "lever, k_element, k_spring = r_eff, 0.9 * k_t_sc, k_bend",
           "bending scale element rate 10% low"),
    # --- tension ---------------------------------------------------------------------------
    Mutant("tension-ke-x0.9", "tension", S, "2.0 * r_eff / sp.d_s, k_sc, k_s, 0.0",
           "2.0 * r_eff / sp.d_s, 0.9 * k_sc, k_s, 0.0", "tension scale chain rate 10% low"),
    Mutant("tension-lever-half", "tension", S, "2.0 * r_eff / sp.d_s, k_sc, k_s, 0.0",
           "r_eff / sp.d_s, k_sc, k_s, 0.0", "tension lever K = r_eff/d_s (factor 2 lost)"),
    Mutant("eq3-constant", "tension", S, "return 4.0 * G * j / (spring.n_c",
           "return 4.4 * G * j / (spring.n_c", "Eq. 3 constant 4 -> 4.4"),
    Mutant("tension-slip-speed", "friction", E, 'else 2.0 * d["r_eff"] / (v("n_c") * v("d_s"))',
           'else d["r_eff"] / (v("n_c") * v("d_s"))', "tension slip speed halved (Eq. 1)"),
    # --- bending -----------------------------------------------------------------------------
    Mutant("eq17-repeat-dropped", "bending", S, "return k_t_s + k_b_s + k_b_s  #",
           "return k_t_s + k_b_s  #", "Eq. 17 as printed without its repeated term"),
    Mutant("eq17-series-as-parallel", "bending", S,
           "return 1.0 / (1.0 / k_t_s + 1.0 / k_b_s)", "return k_t_s + k_b_s",
           "series coil compliance computed as parallel"),
    Mutant("eq12-constant", "bending", S, "return 2.0 * G * j / (spring.n_c",
           "return 2.2 * G * j / (spring.n_c", "Eq. 12 constant 2 -> 2.2"),
    Mutant("theta0-half", "bending", "parameters.py", "return l_s0 / r_0  # Table 1",
           "return l_s0 / (2.0 * r_0)  # Table 1", "initial bend l_s0/(2 r_0)"),
    Mutant("module-damping-arm", "bending", K,
           "f_module = k_b * xn + sigma_b * qd * arm_inv",
           "f_module = k_b * xn + sigma_b * qd", "module viscosity not divided by the arm"),
    Mutant("module-damping-sign", "options", E,
           "np.abs(sigma_b) if opt.module_damping is ModuleDamping.DISSIPATIVE",
           "sigma_b if opt.module_damping is ModuleDamping.DISSIPATIVE",
           "dissipative module keeps the printed negative sigma_B"),
    Mutant("arm-r-doubled", "options", K, "arm_inv = theta / length",
           "arm_inv = theta / (2.0 * length)", "force_arm=r: arm 2 l/theta"),
    Mutant("bending-slip-speed", "friction", E, 'v_scale = d["r_eff"] if bending else',
           'v_scale = 2.0 * d["r_eff"] if bending else', "bending slip speed doubled (Eq. 10)"),
    # --- friction ----------------------------------------------------------------------------
    Mutant("stribeck-v0-doubled", "friction", F, "r = v_abs / v_0", "r = v_abs / (2.0 * v_0)",
           "Stribeck velocity doubled"),
    Mutant("viscous-sign", "friction", F, "+ sigma_s * v_abs  # Eq. (6)",
           "- sigma_s * v_abs  # Eq. (6)", "viscous term with the wrong sign"),
    Mutant("eq7-numerator", "friction", F, "return (cos_a + c * sin_a) / den",
           "return (cos_a - c * sin_a) / den", "Eq. 7 numerator sign"),
    Mutant("eq7-denominator", "friction", F, "den = sin_a - c * cos_a",
           "den = sin_a + c * cos_a", "Eq. 7 denominator sign"),
    Mutant("eq4-sign", "friction", F, "- sense * mu_s * (f_j * cos_a",
           "+ sense * mu_s * (f_j * cos_a", "Eq. 4 slip indicator friction term sign"),
    Mutant("backlash-one-fcb", "friction", K, "l_return = min(l_kin, l_static) - 2.0 * cb * f_t",
           "l_return = min(l_kin, l_static) - 1.0 * cb * f_t", "backlash correction f_Cb, not 2"),
    Mutant("backlash-max", "friction", K, "l_return = min(l_kin, l_static) - 2.0 * cb * f_t",
           "l_return = max(l_kin, l_static) - 2.0 * cb * f_t",
           "backlash from the higher ride-up limit (issue 9.1 reverted)"),
    Mutant("no-stick-above-trial", "friction", K, "if l_kin >= f:  # |C(v)| > mu_s",
           "if False:  # |C(v)| > mu_s", "a ride-up may raise the force (issue 9.1 reverted)"),
    Mutant("cone-not-reversed", "options", K, "g_cone = flank_ratio(-c_mag, sin_a, cos_a)",
           "g_cone = flank_ratio(0.5 * -c_mag, sin_a, cos_a)", "cone return limit at C/2"),
    Mutant("ride-up-forgets-direction", "friction", K,
           "return big_q, q - big_q / k_e, d, RIDE_UP, d\n    if s != 0.0",
           "return big_q, q - big_q / k_e, 0.0, RIDE_UP, d\n    if s != 0.0",
           "riding up does not remember it slips: the static limit every step"),
    Mutant("slider-offset-sign", "friction", K, "s_new = q - big_q / k_e\n        if s_new",
           "s_new = q + big_q / k_e\n        if s_new", "slide-down slider offset sign"),
    Mutant("coulomb-base-as-printed", "options", E, "(0.5 if halve else 1.0)",
           "(1.0 if halve else 1.0)", "coulomb_base=as-printed not halved"),
    Mutant("per-contact-speed", "options", E, 'v_scale / (2.0 * math.pi / v("phi_sc"))',
           'v_scale / (math.pi / v("phi_sc"))', "per-contact slip speed: scales per turn halved"),
    Mutant("unjammed-slider-static", "tension", K, "carry[r, R_S] = q\n",
           "carry[r, R_S] = 0.0\n",
           "unjammed: the slider does not follow q"),
    # --- kinematics --------------------------------------------------------------------------
    Mutant("paper-rate-no-theta", "kinematics", K,
           "return length * math.sin(theta) / theta  # Eq. (10)",
           "return length * math.sin(theta)  # Eq. (10)", "dx_e/dtheta = l sin theta"),
    Mutant("arc-tip-offset", "kinematics", K, "return length * 2.0 * h * h / theta",
           "return length * 2.0 * h * h / theta * 1.01", "arc-tip offset 1% long"),
    Mutant("lever-angle", "kinematics", K, "return target / r_e", "return 0.5 * target / r_e",
           "lever kinematics: half the angle"),
    Mutant("arc-path-length", "kinematics", K, "return acc * half", "return acc * half * 1.01",
           "arc-tip path 1% long"),
    Mutant("newton-tolerance", "kinematics", K, "_NEWTON_STEP_TOL = 1e-8",
           "_NEWTON_STEP_TOL = 1e-2", "kinematics solved to 1e-2 only"),
    Mutant("eq19-rate-half", "protocol", P, "self.amplitude * (2.0 * np.pi / self.period)",
           "self.amplitude * (np.pi / self.period)", "Eq. 19 rate halved"),
    # --- metrics -----------------------------------------------------------------------------
    Mutant("loop-rectangle-rule", "metrics", K,
           "0.5 * (f_total + carry[r, R_F_PREV]) * (xn - x[n - 1])", "f_total * (xn - x[n - 1])",
           "loop energy by the rectangle rule"),
    Mutant("loading-excludes-turn", "metrics", K, "loading = n <= turn", "loading = n < turn",
           "the loading branch stops one sample before the turn"),
    Mutant("slope-denominator", "metrics", K, "den = n * sxx - sx * sx",
           "den = n * sxx - 0.9 * sx * sx", "least-squares slope denominator"),
    Mutant("elastic-after-break", "metrics", K, "PLASTIC_SUMS if carry[r, R_BROKE] != 0.0 else",
           "PLASTIC_SUMS if carry[r, R_BROKE] != 0.0 and n > metrics[r, M_BREAK_INDEX] else",
           "the break sample counted in the elastic branch"),
    # --- pressure (section 7 extension) -----------------------------------------------------
    Mutant("pressure-gain-swap", "pressure", E, '* (1.0 + v("a_k") * p_hat)',
           '* (1.0 + v("a_s") * p_hat)', "module gain a_s instead of a_k"),
    Mutant("c-int-half", "pressure", E, 'eff = f_t + v("c_int") * p_hat',
           'eff = f_t + 0.5 * v("c_int") * p_hat', "interaction c_int halved"),
    Mutant("jammed-only-coupling", "pressure", E, "_where(f_t <= 0.0, f_t, eff)",
           "_where(f_t < 0.0, f_t, eff)", "jammed-only coupling also couples a slack wire"),
    Mutant("sigma-B-pressure", "pressure", E, 'sigma_b = v("sigma_B") * (1.0 + v("a_s") * p_hat)',
           'sigma_b = v("sigma_B") * (1.0 + 0.5 * v("a_s") * p_hat)', "viscosity gain halved"),
    # --- derived constants -------------------------------------------------------------------
    Mutant("r-eff-published", "tension", S, "/ 4.0 / _PUBLISHED_LENGTH_UNIT",
           "/ 2.0 / _PUBLISHED_LENGTH_UNIT", "Eq. 1 as published with /2"),
    Mutant("r-eff-uniform-pressure", "options", S, "return 2.0 / 3.0 * (r_o**3",
           "return 3.0 / 4.0 * (r_o**3", "uniform-pressure radius 3/4"),
    Mutant("saint-venant", "options", S, "0.21 * r * (1.0 - r**4 / 12.0)",
           "0.25 * r * (1.0 - r**4 / 12.0)", "Saint-Venant constant 0.21 -> 0.25"),
    # the layer around the kernel (issue 21)
    Mutant("break-force-row-in-N", "surface", "results.py",
           '("break_force_N", "break force", "mN", 1e3, None)',
           '("break_force_N", "break force", "mN", 1.0, None)',
           "break force row in N under its mN label (1.189 for 1189)", tests=SURFACE),
    Mutant("compare-columns-A-over-B", "surface", "cli/model.py",
           "*[format_value(_over(v, vals[0])) for v in vals[1:]]])\n    for key",
           "*[format_value(_over(vals[0], v)) for v in vals[1:]]])\n    for key",
           "compare's B/A columns show A/B", tests=SURFACE),
    Mutant("compare-vs-first-inverted", "surface", "cli/model.py",
           "_over(fl.get(k), flat[0].get(k))", "_over(flat[0].get(k), fl.get(k))",
           "compare --json vs_first is first/design", tests=SURFACE),
    Mutant("kpa-x100", "surface", "parameters.py", '"display_unit": "kPa", "scale": 1e3',
           '"display_unit": "kPa", "scale": 1e2', "kPa converted x100: p=50 runs at 5 kPa",
           tests=SURFACE),
    Mutant("value-in-si", "surface", "scenario.py",
           "return v if math.isinf(v) else v / quantity(name).scale", "return v",
           "Scenario.value() in SI (metres for mm parameters)", tests=SURFACE),
    Mutant("changes-off-1e-9", "surface", "scenario.py", "    d = si / scale\n",
           "    d = si / scale * (1.0 + 1e-9)\n", "changes() and links 1e-9 relative off",
           tests=SURFACE),
    Mutant("link-rounds-values", "surface", "app/links.py",
           "urlencode([(k, v) for k, v in pairs",
           'urlencode([(k, f"{float(v):.9g}" if v[:1].isdigit() else v) for k, v in pairs',
           "a link's numbers rounded to 9 digits (about 1e-9 relative)", tests=SURFACE),
    Mutant("hysteresis-5-to-50", "surface", "validate.py", "HYSTERESIS_LOW = 0.05",
           "HYSTERESIS_LOW = 0.50", "validate's 'low hysteresis' threshold 5% -> 50%",
           tests=SURFACE),
    Mutant("small-change-10-to-30", "surface", "validate.py", "SMALL_CHANGE = 0.10",
           "SMALL_CHANGE = 0.30", "validate's 'small change' threshold 10% -> 30%",
           tests=SURFACE),
    Mutant("claim9-never-not", "surface", "validate.py",
           "if fraction is None or fraction >= 2.0 * HYSTERESIS_LOW:",
           "if fraction is None:", "claim 9 can never be 'not' (issue 21.3)", tests=SURFACE),
    Mutant("note-always-short", "surface", "validate.py",
           "'short of' if gap < 0 else 'over'", "'short of'",
           "an increase over the claim is called short (issue 21.3)", tests=SURFACE),
    Mutant("no-radians-warning", "surface", "parameters.py", "0.0 < display <= self.hi",
           "0.0 < display < 0.0", "radians typed as degrees pass silently (issue 21.7)",
           tests=SURFACE),
    Mutant("file-values-in-si", "surface", "paramfile.py",
           "if float(text) * scale != si:", "if True:",
           "files keep SI values (d_s 0.038200000000000005 m, issue 21.7)", tests=SURFACE),
    Mutant("v2-read-as-display", "surface", "paramfile.py",
           'si = "schema_version" not in doc or version < 3',
           'si = "schema_version" not in doc or version < 2',
           "version 2 files (SI) read as --set units", tests=SURFACE),
    Mutant("validate-steps-traceback", "surface", "cli/model.py",
           'except ValueError as e:\n        raise CliError(f"--steps {args.steps}: {e}")',
           'except KeyError as e:\n        raise CliError(f"--steps {args.steps}: {e}")',
           "validate --steps 2000000 prints a traceback (issue 21.7)", tests=SURFACE),
    # fit and measurements (issue 21)
    Mutant("fit-covariance-x1.21", "fit", "fit/uncertainty.py",
           "cov[np.ix_(live, live)] = 0.5 * (sandwich + sandwich.T)",
           "cov[np.ix_(live, live)] = 0.605 * (sandwich + sandwich.T)",
           "fit covariance 1.21 x: standard errors and intervals 10% wide", FIT_TESTS),
    Mutant("fit-s2-over-dof-plus-3", "fit", "fit/uncertainty.py",
           "out[i:j] = float(np.mean(r[i:j] ** 2)) * n / (n - p)",
           "out[i:j] = float(np.mean(r[i:j] ** 2)) * n / (n - p + 3)",
           "fit residual variance over dof + 3", FIT_TESTS),
    Mutant("fit-normal-quantile", "fit", "fit/uncertainty.py", "stats.t.ppf(0.975, dof)",
           "stats.norm.ppf(0.975)", "fit intervals with the normal quantile, not t(n - p)",
           FIT_TESTS),
    Mutant("fit-sigma-over-n", "fit", "fit/__init__.py", "math.sqrt(2.0 * cost / dof)",
           "math.sqrt(2.0 * cost / prob.n)", "fit residual sd over n, not n - p", FIT_TESTS),
)

# Survivors that cannot change any result, with the reason (see the module docstring).
EQUIVALENT: dict[str, str] = {}


def _path(root: Path, m: Mutant) -> Path:
    return root / m.file if m.file.startswith("app/") else root / "scalejam_core" / m.file


def _apply(m: Mutant, dest: Path) -> None:
    # in the copy, app/ is under its import name (see _copy)
    path = (dest / "scalejam_app" / m.file.removeprefix("app/") if m.file.startswith("app/")
            else _path(dest, m))
    text = path.read_text()
    count = text.count(m.old)
    if count != 1:
        raise SystemExit(f"mutant {m.name}: {m.old!r} occurs {count} times in {m.file}")
    path.write_text(text.replace(m.old, m.new))


def _copy(dest: Path) -> None:
    """The two packages under their import names (app/ is installed as scalejam_app), so that
    with PYTHONPATH=dest the copies, not the editable install, are what the tests import."""
    for package, name in ((PACKAGE, "scalejam_core"), (ROOT / "app", "scalejam_app")):
        shutil.copytree(package, dest / name,
                        ignore=shutil.ignore_patterns("__pycache__", "*.nbi", "*.nbc"))


def run_one(m: Mutant | None, tests: list[str], timeout: float) -> tuple[str, str, float]:
    """(verdict, detail, seconds) for one mutant (None: the unmutated copy)."""
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="scalejam-mutant-") as tmp:
        dest = Path(tmp)
        _copy(dest)
        if m is not None:
            _apply(m, dest)
        env = {**os.environ, "NUMBA_CACHE_DIR": str(dest / "numba-cache"),
               "PYTHONDONTWRITEBYTECODE": "1", "PYTHONPATH": str(dest)}
        env.pop("CI", None)  # the developer profile of the property tests is enough here
        where = subprocess.run([sys.executable, "-c", "import scalejam_core, scalejam_app; "
                                "print(scalejam_core.__file__); print(scalejam_app.__file__)"],
                               cwd=dest, env=env, capture_output=True, text=True, check=False)
        found = where.stdout.split()
        if len(found) != 2 or not all(f.startswith(str(dest)) for f in found):
            raise SystemExit(f"the copy is not what is imported: {where.stdout}{where.stderr}")
        if m is not None and m.tests:
            tests = list(m.tests)
        cmd = [sys.executable, "-m", "pytest", "-x", "-q", "-p", "no:cacheprovider",
               f"--rootdir={ROOT}", "-c", str(ROOT / "pyproject.toml"),
               *[str(ROOT / t) for t in tests]]
        try:
            r = subprocess.run(cmd, cwd=dest, env=env, capture_output=True, text=True,
                               timeout=timeout, check=False)
        except subprocess.TimeoutExpired:
            return "caught", f"timed out after {timeout:.0f} s", time.perf_counter() - t0
    lines = [ln for ln in r.stdout.splitlines() if ln.startswith(("FAILED", "ERROR"))]
    lines += [ln for ln in r.stdout.splitlines() if "Error" in ln]
    detail = lines[0] if lines else (r.stdout.strip().splitlines() or [""])[-1]
    verdict = "survived" if r.returncode == 0 else "caught"
    found = re.search(r"tests/test_\w+\.py(::\S*)?", detail)
    if found:  # FAILED ../../path/to/repo/tests/x.py::name -> FAILED tests/x.py::name
        detail = f"{detail.split(' ', 1)[0]} {found.group(0)}"
    return verdict, detail, time.perf_counter() - t0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("names", nargs="*", help="mutants to run (default: all)")
    ap.add_argument("--list", action="store_true", help="list the mutants and exit")
    ap.add_argument("--jobs", type=int, default=1, help="mutants run at once (default 1)")
    ap.add_argument("--timeout", type=float, default=900.0, help="seconds per mutant")
    ap.add_argument("--tests", nargs="+", default=TESTS, help="test files to run")
    args = ap.parse_args(argv)
    by_name = {m.name: m for m in MUTANTS}
    if len(by_name) != len(MUTANTS):
        raise SystemExit("mutant names must be unique")
    if args.list:
        for m in MUTANTS:
            print(f"{m.name:28} {m.area:11} {m.file:14} {m.what}")
        return 0
    unknown = [n for n in args.names if n not in by_name]
    if unknown:
        raise SystemExit(f"unknown mutants: {', '.join(unknown)}")
    chosen = [by_name[n] for n in args.names] if args.names else list(MUTANTS)
    for m in chosen:  # fail early on a substitution that does not apply
        text = _path(ROOT, m).read_text()
        if text.count(m.old) != 1:
            raise SystemExit(f"mutant {m.name}: {m.old!r} occurs {text.count(m.old)} times "
                             f"in {m.file}")
    baseline = [*args.tests, *sorted({t for m in chosen for t in m.tests} - set(args.tests))]
    verdict, detail, secs = run_one(None, baseline, args.timeout)
    if verdict != "survived":
        raise SystemExit(f"the unmutated copy fails the tests: {detail}")
    print(f"unmutated copy passes ({secs:.0f} s); {len(chosen)} mutants", flush=True)
    results: dict[str, tuple[str, str, float]] = {}
    with concurrent.futures.ThreadPoolExecutor(max_workers=max(1, args.jobs)) as pool:
        futures = {pool.submit(run_one, m, list(m.tests) or args.tests, args.timeout): m
                   for m in chosen}
        for fut in concurrent.futures.as_completed(futures):
            m = futures[fut]
            results[m.name] = fut.result()
            v, d, s = results[m.name]
            print(f"  {m.name:28} {v:8} {s:5.0f} s  {d[:90]}", flush=True)
    print(f"\n{'mutant':28} {'area':11} {'verdict':9} what / caught by")
    caught = 0
    for m in chosen:
        v, d, _ = results[m.name]
        caught += v == "caught"
        why = EQUIVALENT.get(m.name, "")
        print(f"{m.name:28} {m.area:11} {v:9} {m.what}" + (f"\n{'':50}-> {d[:100]}"
                                                            if v == "caught" else
                                                            f"\n{'':50}equivalent: {why}"
                                                            if why else
                                                            f"\n{'':50}NOT EXPLAINED"))
    print(f"\ncaught {caught}/{len(chosen)} = {caught / len(chosen):.0%}")
    unexplained = [m.name for m in chosen
                   if results[m.name][0] == "survived" and m.name not in EQUIVALENT]
    if unexplained:
        print(f"survivors without an explanation: {', '.join(unexplained)}")
    return 1 if unexplained else 0


if __name__ == "__main__":
    raise SystemExit(main())
