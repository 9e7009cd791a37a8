#!/usr/bin/env python3
"""Songs that are not in the corpus, made from it: each track played faster or slower.

usage: scripts/tempo_variants.py MUSIC_DIR OUT_DIR [--factor 0.8 --factor 1.25]
                                 [--track Nebula --track ninesix ...]

Every chosen track is mixed to mono and written as OUT_DIR/<stem>_x<factor>.wav with the
same samples at `factor` times its sample rate, as a record played at another speed: its
tempo, pitch and every interval scale by `factor` together (a 100 BPM song at 0.8 is an
80 BPM song a major third lower). The beat tracker, the tempo's choice of metrical level,
the half-time rule and the style prior then meet tempos and sounds the corpus does not
hold, with known ground truth for the tempo (docs/evaluation.md, "Songs played at another
speed"). Needs numpy and soundfile.
"""
import argparse
import pathlib

import numpy as np
import soundfile as sf

AUDIO = {".ogg", ".wav", ".flac", ".mp3"}
# Full-length tracks from the 71-144 BPM range of the corpus, so that 0.8 and 1.25 reach
# 60-180 BPM.
DEFAULT_TRACKS = ["Nebula", "hr3-mirror", "ninesix", "sixtyfour_", "hr3-rlyeh",
                  "freezingpoint", "chaos-fog"]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("music_dir")
    ap.add_argument("out_dir")
    ap.add_argument("--factor", type=float, action="append", default=None)
    ap.add_argument("--track", action="append", default=None,
                    help="file stem to use (repeatable; default: seven full-length tracks)")
    args = ap.parse_args()
    factors = args.factor or [0.8, 1.25]
    wanted = args.track or DEFAULT_TRACKS
    files = {p.stem: p for p in pathlib.Path(args.music_dir).rglob("*")
             if p.suffix.lower() in AUDIO}
    missing = [t for t in wanted if t not in files]
    if missing:
        raise SystemExit(f"not in {args.music_dir}: {', '.join(missing)}")
    out = pathlib.Path(args.out_dir)
    out.mkdir(parents=True, exist_ok=True)
    for stem in wanted:
        y, sr = sf.read(str(files[stem]), dtype="float32", always_2d=True)
        mono = y.mean(axis=1)
        for f in factors:
            path, rate = out / f"{stem}_x{f:g}.wav", int(round(sr * f))
            sf.write(str(path), mono, rate, subtype="PCM_16")
            print(f"{path}: {len(mono) / rate:.1f} s at {rate} Hz")


if __name__ == "__main__":
    main()
