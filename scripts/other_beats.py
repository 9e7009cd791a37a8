#!/usr/bin/env python3
"""Beat times of every track of a music folder from another beat tracker, one file per
track (OUT_DIR/<track file name>.txt, one time in seconds per line), for
`scripts/evaluate_all.py --beats-dir OUT_DIR` and `dancegraph evaluate --beats`.

usage: scripts/other_beats.py MUSIC_DIR OUT_DIR --tracker essentia|madmom|librosa|librosa-dance

essentia: `pip install essentia` (RhythmExtractor2013, multifeature, 44.1 kHz).
madmom:   madmom 0.16.1 (RNNBeatProcessor + DBNBeatTrackingProcessor, 100 fps). It
          predates NumPy 1.24 and Python 3.10: use an environment with numpy<1.24 on
          Python <= 3.9; audio is read with soundfile and resampled to 44.1 kHz here,
          so no ffmpeg is needed.
librosa:  librosa 0.11 `beat_track` with its defaults, on `librosa.load` at 22 050 Hz
          (the tracker this service's follows, but for the tempo's choice and the beat
          envelope: docs/music-analysis.md).
librosa-dance: librosa as the dance-generation literature computes the music beats of
          its beat-alignment score (Bailando, EDGE): 30 720 Hz, hop 512, its tempo
          estimate as `start_bpm`, tightness 100.
"""
import argparse
import pathlib
import sys

AUDIO = {".ogg", ".wav", ".flac", ".mp3"}


def essentia_beats(path):
    import essentia.standard as es
    y = es.MonoLoader(filename=str(path), sampleRate=44100)()
    _, beats, _, _, _ = es.RhythmExtractor2013(method="multifeature")(y)
    return list(beats)


def madmom_beats(path):
    from math import gcd
    import numpy as np
    import soundfile as sf
    from scipy.signal import resample_poly
    from madmom.audio.signal import Signal
    from madmom.features.beats import DBNBeatTrackingProcessor, RNNBeatProcessor
    data, sr = sf.read(str(path), dtype="float32", always_2d=True)
    mono = data.mean(axis=1)
    if sr != 44100:
        g = gcd(44100, sr)
        mono = resample_poly(mono, 44100 // g, sr // g).astype(np.float32)
    act = RNNBeatProcessor()(Signal(mono, sample_rate=44100))
    return list(DBNBeatTrackingProcessor(fps=100)(act))


def librosa_beats(path):
    import librosa
    y, sr = librosa.load(str(path), sr=22050, mono=True)
    _, beats = librosa.beat.beat_track(y=y, sr=sr, units="time")
    return list(beats)


def librosa_dance_beats(path):
    import librosa
    sr, hop = 15360 * 2, 512
    y, _ = librosa.load(str(path), sr=sr, mono=True)
    envelope = librosa.onset.onset_strength(y=y, sr=sr)
    start_bpm = librosa.feature.tempo(y=y, sr=sr)[0]
    _, beats = librosa.beat.beat_track(onset_envelope=envelope, sr=sr, hop_length=hop,
                                       start_bpm=start_bpm, tightness=100)
    return list(librosa.frames_to_time(beats, sr=sr, hop_length=hop))


TRACKERS = {"essentia": essentia_beats, "madmom": madmom_beats, "librosa": librosa_beats,
            "librosa-dance": librosa_dance_beats}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("music_dir")
    ap.add_argument("out_dir")
    ap.add_argument("--tracker", choices=sorted(TRACKERS), required=True)
    args = ap.parse_args()
    track = TRACKERS[args.tracker]
    out = pathlib.Path(args.out_dir)
    out.mkdir(parents=True, exist_ok=True)
    for p in sorted(pathlib.Path(args.music_dir).rglob("*")):
        if p.suffix.lower() not in AUDIO:
            continue
        beats = track(p)
        (out / f"{p.name}.txt").write_text("".join(f"{b:.3f}\n" for b in beats))
        print(f"{p.name}: {len(beats)} beats", file=sys.stderr)


if __name__ == "__main__":
    main()
