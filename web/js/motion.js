// A BVH dance as bones and per-frame samples. three's BVHLoader parses the
// hierarchy and turns each joint's Euler channels into quaternions; sampling
// is done here, by frame index, so a pose is a pure function of time: the
// player sets the time from the audio clock and nothing else.

import { Quaternion, Vector3 } from './three.module.js';
import { BVHLoader } from './BVHLoader.js';

export class Motion {
  constructor(skeleton, clip) {
    this.bones = skeleton.bones;
    this.root = skeleton.bones[0];
    const byName = new Map();
    for (const b of this.bones) if (b.type !== 'ENDSITE' && !byName.has(b.name)) byName.set(b.name, b);
    this.tracks = [];
    let frames = 0;
    let frameTime = 1 / 30;
    for (const track of clip.tracks) {
      const dot = track.name.lastIndexOf('.');
      const bone = byName.get(track.name.slice(0, dot));
      const kind = track.name.slice(dot + 1);
      if (!bone || (kind !== 'position' && kind !== 'quaternion')) continue;
      this.tracks.push({ bone, kind, values: track.values });
      frames = Math.max(frames, track.times.length);
      if (track.times.length > 1) frameTime = track.times[1] - track.times[0];
    }
    this.frameCount = frames;
    this.frameTime = frameTime > 0 ? frameTime : 1 / 30;
    this.duration = Math.max(0, (frames - 1) * this.frameTime);
    this._q = new Quaternion();
  }

  /** Pose the bones at `t` seconds (clamped to the dance), between the two nearest frames. */
  applyAt(t) {
    const last = this.frameCount - 1;
    if (last < 0) return;
    const f = Math.min(Math.max(t / this.frameTime, 0), last);
    const i0 = Math.floor(f);
    const i1 = Math.min(i0 + 1, last);
    const a = f - i0;
    for (const { bone, kind, values } of this.tracks) {
      if (kind === 'quaternion') {
        Quaternion.slerpFlat(this._qa || (this._qa = [0, 0, 0, 1]), 0, values, i0 * 4, values, i1 * 4, a);
        bone.quaternion.fromArray(this._qa);
      } else {
        const p = i0 * 3;
        const q = i1 * 3;
        bone.position.set(
          values[p] + (values[q] - values[p]) * a,
          values[p + 1] + (values[q + 1] - values[p + 1]) * a,
          values[p + 2] + (values[q + 2] - values[p + 2]) * a,
        );
      }
    }
    this.root.updateMatrixWorld(true);
  }

  /** Lowest and highest world height of any joint over `samples` frames, and the bind-pose height. */
  extent(samples = 40) {
    const v = new Vector3();
    let min = Infinity;
    let max = -Infinity;
    for (let k = 0; k < samples; k++) {
      this.applyAt((this.duration * k) / Math.max(samples - 1, 1));
      for (const b of this.bones) {
        b.getWorldPosition(v);
        min = Math.min(min, v.y);
        max = Math.max(max, v.y);
      }
    }
    this.applyAt(0);
    return { min, max };
  }
}

/** Parse BVH text; throws on text that is not BVH. */
export function parseBvh(text) {
  if (!/^\s*HIERARCHY/.test(text)) throw new Error('not a BVH file');
  const { skeleton, clip } = new BVHLoader().parse(text);
  return new Motion(skeleton, clip);
}
