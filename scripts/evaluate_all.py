#!/usr/bin/env python3
"""Run `matched` (seed 0) and `random` (seeds 0-2) on every track of a music folder,
evaluate every dance from its written BVH, and print the docs/evaluation.md tables.

usage: scripts/evaluate_all.py MUSIC_DIR [--bin target/release/dancegraph]
                               [--database URL] [--style any] [--json OUT]
                               [--beats-dir DIR] [--from-json OUT]

--beats-dir (repeatable): beat times from another tracker, DIR/<track file name>.txt (one
time in seconds per line); each dance is also scored against them (`evaluate --beats`).
"""
import atexit
import argparse
import json
import pathlib
import statistics
import subprocess
import sys
import shutil
import tempfile

AUDIO = {".ogg", ".wav", ".flac", ".mp3", ".m4a", ".mp4"}


def run(cmd):
    out = subprocess.run([str(c) for c in cmd], capture_output=True, text=True)
    if out.returncode != 0:
        raise RuntimeError(f"{' '.join(map(str, cmd))}: {out.stderr.strip()}")
    return out.stdout


def dance(args, db, tmp, track, strategy, seed):
    stem = f"{track.stem}-{strategy}-{seed}"
    bvh, rep = tmp / f"{stem}.bvh", tmp / f"{stem}.json"
    run([args.bin, "generate", track, "-o", bvh, "--database", db, "--strategy", strategy,
         "--seed", seed, "--style", args.style, "--report", rep])
    e = json.loads(run([args.bin, "evaluate", "--music", track, "--bvh", bvh, "--report", rep, "--json"]))
    r = json.loads(rep.read_text())
    e["report"] = r
    for d in args.beats_dir:
        other = pathlib.Path(d) / f"{track.name}.txt"
        if other.exists():
            o = json.loads(run([args.bin, "evaluate", "--music", track, "--bvh", bvh, "--beats",
                                other, "--json"]))
            e.setdefault("other_beats", {})[pathlib.Path(d).name] = {
                k: o[k] for k in ("bas_aist", "bas_aist_chance", "bas_aist_excess",
                                  "bas_aist_early_excess", "bas_bailando_excess",
                                  "phase_concentration")}
    return e


def source_s(e=None):
    """Seconds of distinct source motion a dance plays (`warp.source_s`; n/a from a build
    without it or without a dance)."""
    v = (e or {}).get("report", {}).get("warp", {}).get("source_s")
    return "n/a" if v is None else f"{v:.0f}"


def fmt(v, d=3):
    return "n/a" if v is None else f"{v:.{d}f}"


def mean(xs):
    xs = [x for x in xs if x is not None]
    return sum(xs) / len(xs) if xs else None


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("music_dir")
    ap.add_argument("--bin", default="target/release/dancegraph")
    ap.add_argument("--database", default=None)
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--style", default="any")
    ap.add_argument("--json", default=None, help="also write every evaluation here")
    ap.add_argument("--beats-dir", action="append", default=[],
                    help="another tracker's beats, <track>.txt (may be repeated)")
    ap.add_argument("--from-json", default=None,
                    help="print the tables of an earlier --json file instead of running")
    args = ap.parse_args()
    if args.from_json:
        rows = [(t["track"], t["matched"], t["random"])
                for t in json.loads(pathlib.Path(args.from_json).read_text())]
        tables(args, rows)
        return
    tmp = pathlib.Path(tempfile.mkdtemp())
    # Every dance is written here (~300 MB for the bundled tracks): gone at exit.
    atexit.register(shutil.rmtree, tmp, True)
    db = args.database or f"sqlite://{tmp / 'eval.db'}"
    tracks = sorted(p for p in pathlib.Path(args.music_dir).rglob("*") if p.suffix.lower() in AUDIO)
    rows = []
    for track in tracks:
        m = dance(args, db, tmp, track, "matched", 0)
        rs = [dance(args, db, tmp, track, "random", s) for s in range(args.seeds)]
        rows.append((track.name, m, rs))
        print(f"done {track.name}", file=sys.stderr)
    if args.json:
        pathlib.Path(args.json).write_text(json.dumps(
            [{"track": n, "matched": m, "random": rs} for n, m, rs in rows], indent=1))
    tables(args, rows)


def tables(args, rows):
    print("### Beat alignment (measured from the written BVH)\n")
    print("| track | BPM | BAS matched | chance | excess matched | excess random (mean of 3) | "
          "excess, stamped at the step's start, matched / random | "
          "Bailando excess matched | phase conc. matched | phase conc. random |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for name, m, rs in rows:
        print(f"| {name} | {m['music_tempo_bpm']:.0f} | {fmt(m['bas_aist'])} | {fmt(m['bas_aist_chance'])} | "
              f"{m['bas_aist_excess']:+.3f} | {mean([r['bas_aist_excess'] for r in rs]):+.3f} | "
              f"{m['bas_aist_early_excess']:+.3f} / "
              f"{mean([r['bas_aist_early_excess'] for r in rs]):+.3f} | "
              f"{m['bas_bailando_excess']:+.3f} | {fmt(m['phase_concentration'], 2)} | "
              f"{fmt(mean([r['phase_concentration'] for r in rs]), 2)} |")

    def report_ssm(e):
        # Undefined (reported as 0) below 3 segments, as the BVH's is.
        return e["report"]["ssm_correlation"] if len(e["report"]["segments"]) >= 3 else None

    print("\n### Expressing the music\n")
    print("| track | segments | energy r matched | energy r random | energy r, whole segments, "
          "matched / random | energy r, bars, matched / random | energy variation matched / random | "
          "SSM r report | SSM r BVH | "
          "structure r matched | structure r random (3) | Mantel p | music SSMs agree | motion SSMs agree | styles |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for name, m, rs in rows:
        st = m.get("structure") or {}
        rst = [(r.get("structure") or {}).get("r") for r in rs]
        styles = sorted({s.get("style") or "mixed" for s in m["report"]["segments"]})
        print(f"| {name} | {len(m['report']['segments'])} | {fmt(m['energy_correlation'])} | "
              f"{fmt(mean([r['energy_correlation'] for r in rs]))} | "
              f"{fmt(m.get('energy_correlation_full'))} / "
              f"{fmt(mean([r.get('energy_correlation_full') for r in rs]))} | "
              f"{fmt(m.get('energy_correlation_bars'))} / "
              f"{fmt(mean([r.get('energy_correlation_bars') for r in rs]))} | "
              f"{fmt(m.get('energy_variation'), 2)} / "
              f"{fmt(mean([r.get('energy_variation') for r in rs]), 2)} | {fmt(report_ssm(m))} | "
              f"{fmt(m['ssm_correlation'])} | {fmt(st.get('r'))} | "
              f"{' '.join(fmt(x, 2) for x in rst)} | {fmt(st.get('mantel_p'))} | "
              f"{fmt(st.get('music_agreement'), 2)} | {fmt(st.get('motion_agreement'), 2)} | "
              f"{', '.join(styles)} |")

    print("\n### Motion quality\n")
    print("| track | seam jump matched | foot skate matched | foot skate random | jerk ratio matched | "
          "jerk ratio random (max) | speed range | max speed step / frame | source motion s, matched / random |")
    print("|---|---|---|---|---|---|---|---|---|")
    for name, m, rs in rows:
        w = m["report"]["warp"]
        print(f"| {name} | {fmt(m['seam_jump_ratio'], 2)} | {m['foot_skating']['ratio']:.3f} | "
              f"{mean([r['foot_skating']['ratio'] for r in rs]):.3f} | {m['jerk_ratio']:.1f} | "
              f"{max(r['jerk_ratio'] for r in rs):.1f} | {w['min_speed']:.2f}-{w['max_speed']:.2f} | "
              f"{w['max_speed_step']:.3f} | {source_s(m)} / {source_s(*rs[:1])} |")

    def summary(label, key, fn=mean):
        mv = fn([key(m) for _, m, _ in rows])
        rv = fn([mean([key(r) for r in rs]) for _, _, rs in rows])
        print(f"| {label} | {fmt(mv)} | {fmt(rv)} |")

    print(f"\n### Means over the {len(rows)} files\n")
    print("| measure | matched | random |")
    print("|---|---|---|")
    summary("BAS (AIST++)", lambda e: e["bas_aist"])
    summary("BAS chance (24 phase shifts)", lambda e: e["bas_aist_chance"])
    summary("BAS excess over chance", lambda e: e["bas_aist_excess"])
    summary("BAS excess, worst track", lambda e: e["bas_aist_excess"], min)
    summary("BAS excess, motion beats stamped at the step's start",
            lambda e: e["bas_aist_early_excess"])
    summary("same, worst track", lambda e: e["bas_aist_early_excess"], min)
    summary("Bailando BAS excess", lambda e: e["bas_bailando_excess"])
    summary("phase concentration", lambda e: e["phase_concentration"])
    summary("energy r", lambda e: e["energy_correlation"])
    summary("energy r, whole segments", lambda e: e.get("energy_correlation_full"))
    summary("energy r, bars", lambda e: e.get("energy_correlation_bars"))
    summary("energy variation (CV of segment speed)", lambda e: e.get("energy_variation"))
    summary("SSM r, report", report_ssm)
    summary("SSM r, from the BVH", lambda e: e["ssm_correlation"])
    summary("structure r, other descriptors", lambda e: (e.get("structure") or {}).get("r"))
    summary("seam jump ratio", lambda e: e["seam_jump_ratio"])
    summary("foot skating", lambda e: e["foot_skating"]["ratio"])
    summary("jerk ratio (max / p95)", lambda e: e["jerk_ratio"])
    summary("source motion s per song s", lambda e: e["report"]["warp"]["source_s"] / e["report"]["duration_s"]
            if "source_s" in e["report"]["warp"] else None)
    full = [(n, m, rs) for n, m, rs in rows if len(m["report"]["segments"]) >= 6]
    pos = sum(1 for _, m, _ in full if (m["energy_correlation"] or 0) > 0)
    above = sum(1 for _, m, rs in rows if (m.get("structure") or {}).get("r") is not None and all(
        (m["structure"]["r"] > ((r.get("structure") or {}).get("r") or -9)) for r in rs))
    eight = [(n, m) for n, m, _ in rows if len(m["report"]["segments"]) >= 8]
    sig = sum(1 for _, m in eight if (m.get("structure") or {}).get("mantel_p", 1) < 0.05)
    styles = sorted({s.get("style") or "mixed" for _, m, _ in rows for s in m["report"]["segments"]})
    print(f"\nEnergy r positive on {pos}/{len(full)} tracks with >= 6 segments; structure r above all "
          f"three random walks on {above}/{len(rows)}; Mantel p < 0.05 on {sig}/{len(eight)} tracks with "
          f">= 8 segments; styles used: {', '.join(styles)}.")
    both = [m for _, m, _ in rows if m["ssm_correlation"] is not None and report_ssm(m) is not None]
    if both:
        bvh, rep = mean([m["ssm_correlation"] for m in both]), mean([report_ssm(m) for m in both])
        print(f"SSM r of the matched dances from the BVH against the report's, on the {len(both)} "
              f"tracks with both: {bvh:.3f} / {rep:.3f} = {bvh / rep:.2f}.")
    for label in args.beats_dir:
        label = pathlib.Path(label).name
        other = [(n, m, rs) for n, m, rs in rows if label in m.get("other_beats", {})]
        if not other:
            continue
        ob = lambda e: e.get("other_beats", {}).get(label)
        print(f"\n### Beat alignment against the beats in `{label}` (`--beats-dir`)\n")
        print("| track | BAS matched | chance | excess matched | excess random (mean of 3) | "
              "excess stamped at the step's start, matched | phase conc. matched |")
        print("|---|---|---|---|---|---|---|")
        for name, m, rs in other:
            o = ob(m)
            print(f"| {name} | {fmt(o['bas_aist'])} | {fmt(o['bas_aist_chance'])} | "
                  f"{o['bas_aist_excess']:+.3f} | "
                  f"{mean([ob(r)['bas_aist_excess'] for r in rs if ob(r)]):+.3f} | "
                  f"{o['bas_aist_early_excess']:+.3f} | {fmt(o['phase_concentration'], 2)} |")
        mo = mean([ob(m)["bas_aist_excess"] for _, m, _ in other])
        mr = mean([ob(r)["bas_aist_excess"] for _, _, rs in other for r in rs if ob(r)])
        worst = min(ob(m)["bas_aist_excess"] for _, m, _ in other)
        me = mean([ob(m)["bas_aist_early_excess"] for _, m, _ in other])
        print(f"\n`{label}`: mean excess over {len(other)} tracks: matched {mo:+.3f}, "
              f"random {mr:+.3f}; worst matched {worst:+.3f}; matched, motion beats stamped "
              f"at the step's start, {me:+.3f}.")

if __name__ == "__main__":
    main()
