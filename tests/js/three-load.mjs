// Loads a .glb with three.js' GLTFLoader (no browser: parse() on the bytes) and prints
// what a web page would get: animations with their durations, skinned meshes, bones.
import { readFile } from "node:fs/promises";
import { GLTFLoader } from "three/addons/loaders/GLTFLoader.js";

const file = process.argv[2];
const data = await readFile(file);
const buffer = data.buffer.slice(data.byteOffset, data.byteOffset + data.byteLength);
const gltf = await new Promise((resolve, reject) =>
  new GLTFLoader().parse(buffer, "", resolve, reject),
);
let skinned = 0;
let bones = 0;
gltf.scene.traverse((o) => {
  if (o.isSkinnedMesh) {
    skinned += 1;
    bones = Math.max(bones, o.skeleton.bones.length);
  }
});
console.log(JSON.stringify({
  animations: gltf.animations.map((a) => ({
    name: a.name,
    duration: a.duration,
    tracks: a.tracks.length,
    valid: a.validate(),
  })),
  skinnedMeshes: skinned,
  bones,
}));
