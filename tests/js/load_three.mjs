// Load a .glb with three.js's GLTFLoader under node; print what it found as JSON.
// Usage: node load_three.mjs FILE.glb
import { readFileSync } from "node:fs";
import * as THREE from "three";
import { GLTFLoader } from "three/addons/loaders/GLTFLoader.js";

const file = process.argv[2];
const buf = readFileSync(file);
const arrayBuffer = buf.buffer.slice(buf.byteOffset, buf.byteOffset + buf.byteLength);

const gltf = await new Promise((resolve, reject) =>
  new GLTFLoader().parse(arrayBuffer, "", resolve, reject),
);

const skinned = [];
const lines = [];
gltf.scene.traverse((o) => {
  if (o.isSkinnedMesh) skinned.push(o);
  if (o.isLine) lines.push(o);
});
const out = {
  skinnedMeshes: skinned.map((m) => ({
    name: m.name,
    vertices: m.geometry.attributes.position.count,
    triangles: m.geometry.index ? m.geometry.index.count / 3 : 0,
    bones: m.skeleton.bones.length,
    boneNames: m.skeleton.bones.map((b) => b.name),
    attributes: Object.keys(m.geometry.attributes).sort(),
    vertexColors: m.material.vertexColors === true,
  })),
  lines: lines.map((l) => ({ name: l.name, points: l.geometry.attributes.position.count })),
  animations: gltf.animations.map((a) => ({
    name: a.name,
    duration: a.duration,
    tracks: a.tracks.length,
    trackNames: a.tracks.map((t) => t.name),
    frames: a.tracks[0].times.length,
  })),
};

// Play the clip and read the paws' world positions at a few times.
if (skinned.length && gltf.animations.length) {
  const mixer = new THREE.AnimationMixer(gltf.scene);
  const action = mixer.clipAction(gltf.animations[0]);
  action.setLoop(THREE.LoopOnce, 1);
  action.clampWhenFinished = true; // the last frame stays, instead of wrapping to the first
  action.play();
  const times = JSON.parse(process.argv[3] || "[]");
  out.paws = {};
  let now = 0;
  for (const t of times) {
    mixer.update(t - now);
    now = t;
    gltf.scene.updateMatrixWorld(true);
    for (const b of skinned[0].skeleton.bones) {
      if (b.name.endsWith("_paw")) {
        const p = new THREE.Vector3();
        b.getWorldPosition(p);
        (out.paws[b.name] ||= []).push([p.x, p.y, p.z]);
      }
    }
  }
}
console.log(JSON.stringify(out));
