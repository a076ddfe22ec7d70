#!/usr/bin/env python3
"""Robustness sweep of `softgrasp pickup` over objects, mesh sizes, friction and fingertip radius.

    cargo build --release -p softgrasp-cli
    python3 bench/pickup_sweep.py --bin target/release/softgrasp --out out/pickup_sweep

Grid (defaults): the 4 built-in presets (tomato, orange, steamed-bun, football) x 6-7 mesh edge
lengths per preset (about 2k to 30k tets, see EDGES) x mu in {0.1, 0.34, 1.0} x fingertip radius
R in {0.005, 0.01, 0.02} m. Every other pickup setting is the preset's default.

Each case is its own `softgrasp pickup --object O --edge E --mu MU --radius R --json .. --dump ..
--quiet` process, run one at a time under a per-run wall-clock timeout (`--timeout`, default
120 s). A run that hits the timeout is killed (its whole process group) and recorded as outcome
`timeout`; it is never dropped. Outcomes:

    lifted             exit 0
    <reason>           exit 1, from the JSON `results.reason.reason` (depth_limit,
                       no_force_closure, unsupported, slipped_during_lift, solver_breakdown, ...)
    timeout            killed after --timeout seconds
    bad_input          exit 2
    crash / no_json    any other exit status, or exit 1 without a readable JSON

The tet count of each (object, edge) is read once from `softgrasp mesh --json` (cheap), so it is
known for timeouts too. The `--dump` file is kept only for `solver_breakdown` cases (it then holds
the replayable contact problem of the failing stage: `softgrasp contact replay FILE`); all other
dumps are deleted right after the run.

Output in --out DIR:
    results.csv          one row per case, written as the sweep goes (object, edge, tets,
                         candidates, mu, R,
                         outcome, detail, squeeze_depth_mm, time_s, wall_s, exit, dump);
                         candidates = contact candidate nodes (results.mesh[3]); a failed
                         pickup's squeeze depth is the deepest step reached, in parentheses
    json/<case>.json     the pickup JSON of each case
    dumps/<case>.json    the dumps of the solver_breakdown cases
    summary.md           the markdown summary that is also printed at the end

Reduced sweeps:
    --objects tomato,orange              only these presets
    --sizes-per-object 3                 the 3 smallest meshes (largest edges) of every preset
    --sizes-per-object steamed-bun=3     ... of the steamed bun only; others keep all sizes
    --sizes-per-object 4,steamed-bun=2   both forms together
    --edges football=0.0121,0.0075       explicit edge lengths for a preset (repeatable)
    --mu 0.34   --radius 0.01            subsets of the friction / radius lists
    --timeout 60                         per-run limit, s
    --resume                             skip the cases whose row is already in results.csv
    --cases-from OLD.csv                 only the cases that ended solver_breakdown or timeout
                                         there (--outcomes to pick others)
    --summary-only                       print the summary of an existing results.csv

Python 3 standard library only. Run it niced on a shared machine:
    nice -n 10 python3 bench/pickup_sweep.py ...
"""
import argparse
import csv
import json
import os
import signal
import subprocess
import sys
import time
from collections import OrderedDict

# Edge lengths (m) per preset, largest first; tet counts measured with `softgrasp mesh` at commit
# 094e4f4. The preset defaults are tomato 0.009, orange 0.0099, steamed-bun 0.0088, football 0.0121.
EDGES = OrderedDict([
    ("tomato", [0.009, 0.00765, 0.00648, 0.00558, 0.00477, 0.00414, 0.00378]),  # 2204 .. 28756
    ("orange", [0.0099, 0.00842, 0.00713, 0.00614, 0.00525, 0.00455]),  # 2784 .. 26376
    ("steamed-bun", [0.0088, 0.00748, 0.00634, 0.00546, 0.00466, 0.00405]),  # 2584 .. 25104
    ("football", [0.0145, 0.0121, 0.01028, 0.00871, 0.0075, 0.00641]),  # 2400 .. 25320
])
MUS = [0.1, 0.34, 1.0]
RADII = [0.005, 0.01, 0.02]
OUTCOMES = ["lifted", "depth_limit", "no_force_closure", "unsupported", "slipped_during_lift",
            "solver_breakdown", "timeout", "bad_input", "crash", "no_json"]
FIELDS = ["object", "edge", "tets", "candidates", "mu", "R", "outcome", "detail", "squeeze_depth_mm", "time_s",
          "wall_s", "exit", "dump", "margin_breakdowns"]


def floats(s):
    return [float(x) for x in s.split(",") if x.strip()]


def parse_sizes(spec, objects):
    """'N', 'OBJ=N' or a comma list of both -> {object: N or None}."""
    out = {o: None for o in objects}
    if not spec:
        return out
    for part in spec.split(","):
        part = part.strip()
        if not part:
            continue
        if "=" in part:
            o, n = part.split("=", 1)
            if o not in EDGES:
                sys.exit("--sizes-per-object: unknown object %r" % o)
            out[o] = int(n)
        else:
            for o in objects:
                if out[o] is None:
                    out[o] = int(part)
    return out


def case_name(o, e, mu, r):
    return "%s_e%g_mu%g_R%g" % (o, e, mu, r)


def tet_count(binary, o, e, tmpdir):
    path = os.path.join(tmpdir, "mesh_%s_%g.json" % (o, e))
    if not os.path.exists(path):
        subprocess.run([binary, "mesh", "--object", o, "--edge", repr(e), "--json", path, "--quiet"],
                       check=True, stdout=subprocess.DEVNULL)
    with open(path) as f:
        return json.load(f)["results"]["elements"]


def detail_of(reason):
    if not isinstance(reason, dict):
        return ""
    parts = []
    for k, v in reason.items():
        if k == "reason":
            continue
        if isinstance(v, dict):
            # e.g. status={status: corrector_failed, param: 1.0} -> status=corrector_failed(param=1)
            head = fmt(v.get(k, ""))
            rest = ", ".join("%s=%s" % (kk, fmt(vv)) for kk, vv in v.items() if kk != k)
            v = head + ("(%s)" % rest if rest else "")
        parts.append("%s=%s" % (k, fmt(v)))
    return "; ".join(parts)


def fmt(v):
    if isinstance(v, float):
        return "%.6g" % v
    return str(v)


def run_case(binary, o, e, mu, r, out, timeout, extra=()):
    name = case_name(o, e, mu, r)
    jpath = os.path.join(out, "json", name + ".json")
    dpath = os.path.join(out, "dumps", name + ".json")
    for p in (jpath, dpath):
        if os.path.exists(p):
            os.remove(p)
    cmd = [binary, "pickup", "--object", o, "--edge", repr(e), "--mu", repr(mu), "--radius", repr(r),
           "--json", jpath, "--dump", dpath, "--quiet"] + list(extra)
    t0 = time.monotonic()
    p = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, start_new_session=True)
    try:
        _, err = p.communicate(timeout=timeout)
        rc = p.returncode
    except subprocess.TimeoutExpired:
        os.killpg(p.pid, signal.SIGKILL)
        _, err = p.communicate()
        rc = None
    wall = time.monotonic() - t0
    row = {"object": o, "edge": e, "mu": mu, "R": r, "wall_s": "%.2f" % wall, "exit": "" if rc is None else rc,
           "detail": "", "candidates": "", "squeeze_depth_mm": "", "time_s": "", "dump": "",
           "margin_breakdowns": ""}
    data = None
    if rc is not None and os.path.exists(jpath):
        try:
            with open(jpath) as f:
                data = json.load(f)
        except ValueError:
            data = None
    if rc is None:
        row["outcome"] = "timeout"
        row["detail"] = "killed after %g s" % timeout
    elif rc == 2:
        row["outcome"] = "bad_input"
        tail = err.decode(errors="replace").strip().splitlines()
        row["detail"] = tail[-1] if tail else ""
    elif rc in (0, 1) and data is not None:
        res = data["results"]
        mesh = res.get("mesh") or []
        row["candidates"] = mesh[3] if len(mesh) > 3 else ""
        if res.get("success"):
            row["outcome"] = "lifted"
        else:
            reason = res.get("reason") or {}
            row["outcome"] = reason.get("reason", "unknown") if isinstance(reason, dict) else str(reason)
            row["detail"] = detail_of(reason)
        if res.get("squeeze_depth") is not None:
            row["squeeze_depth_mm"] = "%.2f" % (1e3 * res["squeeze_depth"])
        elif res.get("steps"):
            # failed pickup: the deepest squeeze step reached
            row["squeeze_depth_mm"] = "(%.2f)" % (1e3 * max(s["depth"] for s in res["steps"]))
        margins = res.get("margins")
        if margins:
            # margin tests that broke down (a lifted pickup's grasp margins, issue #10 item 7)
            tests = margins.get("force", []) + margins.get("torque", [])
            row["margin_breakdowns"] = sum(1 for t in tests if t.get("outcome") == "breakdown")
        t = data.get("timing", {}).get("time_s")
        row["time_s"] = "" if t is None else "%.2f" % t
    else:
        row["outcome"] = "crash" if rc not in (0, 1) else "no_json"
        tail = err.decode(errors="replace").strip().splitlines()
        row["detail"] = ("exit %s: " % rc) + (tail[-1] if tail else "")
    if row["outcome"] == "solver_breakdown" and os.path.exists(dpath):
        row["dump"] = dpath
    elif os.path.exists(dpath):
        os.remove(dpath)
    return row


def read_rows(path):
    if not os.path.exists(path):
        return []
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def summary(rows, cmdline=None):
    lines = []
    if cmdline:
        lines += ["Command: `%s`" % cmdline, ""]
    objs = list(OrderedDict.fromkeys(r["object"] for r in rows))
    seen = [o for o in OUTCOMES if any(r["outcome"] == o for r in rows)]
    seen += sorted(set(r["outcome"] for r in rows) - set(seen))
    lines.append("| object | sizes (tets) | cases | " + " | ".join(seen) + " |")
    lines.append("|---|---|---|" + "---|" * len(seen))
    for o in objs + ["all"]:
        rs = rows if o == "all" else [r for r in rows if r["object"] == o]
        tets = sorted(set(int(r["tets"]) for r in rs))
        size = "%d: %d–%d" % (len(tets), tets[0], tets[-1]) if o != "all" else ""
        counts = [sum(1 for r in rs if r["outcome"] == k) for k in seen]
        lines.append("| %s | %s | %d | %s |" % ("**all**" if o == "all" else o, size, len(rs),
                                             " | ".join(str(c) for c in counts)))
    mb = [r for r in rows if r.get("margin_breakdowns") not in (None, "", "0")]
    if any(r.get("margin_breakdowns") not in (None, "") for r in rows):
        lines += ["", "Lifted pickups with a margin test that broke down: %d (%d tests)" % (
            len(mb), sum(int(r["margin_breakdowns"]) for r in mb))]
    bd = [r for r in rows if r["outcome"] == "solver_breakdown"]
    lines += ["", "Solver breakdowns: %d" % len(bd), ""]
    if bd:
        lines.append("| object | edge | tets | μ | R | detail (stage; engine status) | dump |")
        lines.append("|---|---|---|---|---|---|---|")
        for r in bd:
            lines.append("| %s | %s | %s | %s | %s | %s | %s |" % (
                r["object"], r["edge"], r["tets"], r["mu"], r["R"], r["detail"], r["dump"] or "(none)"))
    to = [r for r in rows if r["outcome"] == "timeout"]
    lines += ["", "Timeouts: %d" % len(to), ""]
    if to:
        lines.append("| object | edge | tets | μ | R | detail |")
        lines.append("|---|---|---|---|---|---|")
        for r in to:
            lines.append("| %s | %s | %s | %s | %s | %s |" % (r["object"], r["edge"], r["tets"], r["mu"], r["R"],
                                                           r["detail"]))
    other = [r for r in rows if r["outcome"] in ("crash", "no_json", "bad_input", "unknown")]
    if other:
        lines += ["", "Crashes / bad input: %d" % len(other), ""]
        for r in other:
            lines.append("- %s edge %s μ %s R %s: %s %s" % (r["object"], r["edge"], r["mu"], r["R"], r["outcome"],
                                                          r["detail"]))
    return "\n".join(lines) + "\n"


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter, epilog=__doc__)
    ap.add_argument("--bin", default="target/release/softgrasp", help="softgrasp binary [%(default)s]")
    ap.add_argument("--objects", default=",".join(EDGES), help="comma list [%(default)s]")
    ap.add_argument("--sizes-per-object", default="",
                    help="N and/or OBJ=N: keep the N smallest meshes (largest edges) [all]")
    ap.add_argument("--edges", action="append", default=[], metavar="OBJ=E1,E2,..",
                    help="explicit edge lengths (m) for one preset; repeatable")
    ap.add_argument("--mu", default=",".join(map(str, MUS)), help="friction list [%(default)s]")
    ap.add_argument("--radius", default=",".join(map(str, RADII)), help="fingertip radius list, m [%(default)s]")
    ap.add_argument("--timeout", type=float, default=120.0, help="per-run wall-clock limit, s [%(default)s]")
    ap.add_argument("--out", default="out/pickup_sweep", help="output folder [%(default)s]")
    ap.add_argument("--resume", action="store_true", help="skip cases already in OUT/results.csv")
    ap.add_argument("--pickup-arg", action="append", default=[], metavar="ARG",
                    help="extra argument for every `pickup` run, repeatable (e.g. --pickup-arg=--no-margins)")
    ap.add_argument("--summary-only", action="store_true", help="summarise OUT/results.csv and exit")
    ap.add_argument("--cases-from", metavar="CSV",
                    help="rerun only the cases of an earlier results.csv whose outcome is in --outcomes")
    ap.add_argument("--outcomes", default="solver_breakdown,timeout",
                    help="outcomes picked by --cases-from, comma list [%(default)s]")
    a = ap.parse_args()

    csv_path = os.path.join(a.out, "results.csv")
    if a.summary_only:
        s = summary(read_rows(csv_path))
        print(s)
        return
    objects = [o.strip() for o in a.objects.split(",") if o.strip()]
    for o in objects:
        if o not in EDGES:
            sys.exit("unknown object %r (known: %s)" % (o, ", ".join(EDGES)))
    edges = {o: list(EDGES[o]) for o in objects}
    for spec in a.edges:
        o, es = spec.split("=", 1)
        if o not in EDGES:
            sys.exit("--edges: unknown object %r" % o)
        edges[o] = sorted(floats(es), reverse=True)
    for o, n in parse_sizes(a.sizes_per_object, objects).items():
        if n is not None:
            edges[o] = edges[o][:n]
    mus, radii = floats(a.mu), floats(a.radius)
    binary = os.path.abspath(a.bin)
    for d in ("json", "dumps", "meshes"):
        os.makedirs(os.path.join(a.out, d), exist_ok=True)

    cases = [(o, e, mu, r) for o in objects for e in edges[o] for mu in mus for r in radii]
    if a.cases_from:
        wanted = set(x.strip() for x in a.outcomes.split(",") if x.strip())
        picked = set((row["object"], float(row["edge"]), float(row["mu"]), float(row["R"]))
                     for row in read_rows(a.cases_from) if row["outcome"] in wanted)
        cases = [c for c in cases if c in picked]
        for o in objects:
            edges[o] = [e for e in edges[o] if any(c[0] == o and c[1] == e for c in cases)]
        objects = [o for o in objects if edges[o]]
    done = {}
    if a.resume:
        for row in read_rows(csv_path):
            done[(row["object"], float(row["edge"]), float(row["mu"]), float(row["R"]))] = row
    else:
        with open(csv_path, "w", newline="") as f:
            csv.DictWriter(f, FIELDS).writeheader()
    tets = {(o, e): tet_count(binary, o, e, os.path.join(a.out, "meshes")) for o in objects for e in edges[o]}
    print("%d cases (%s), timeout %g s, binary %s" % (
        len(cases), ", ".join("%s %d sizes" % (o, len(edges[o])) for o in objects), a.timeout, binary), flush=True)
    t_start = time.monotonic()
    rows = []
    for i, (o, e, mu, r) in enumerate(cases):
        if (o, e, mu, r) in done:
            rows.append(done[(o, e, mu, r)])
            continue
        row = run_case(binary, o, e, mu, r, a.out, a.timeout, a.pickup_arg)
        row["tets"] = tets[(o, e)]
        rows.append(row)
        with open(csv_path, "a", newline="") as f:
            csv.DictWriter(f, FIELDS).writerow(row)
        print("[%3d/%d %6.0fs] %-11s edge %-7g tets %-6d mu %-4g R %-5g -> %-19s %6s s  %s" % (
            i + 1, len(cases), time.monotonic() - t_start, o, e, row["tets"], mu, r, row["outcome"], row["wall_s"],
            row["detail"]), flush=True)
    rows = [{k: str(v) for k, v in row.items()} for row in rows]
    s = summary(rows, " ".join(["python3", "bench/pickup_sweep.py"] + sys.argv[1:]))
    with open(os.path.join(a.out, "summary.md"), "w") as f:
        f.write(s)
    print()
    print(s)


if __name__ == "__main__":
    main()
