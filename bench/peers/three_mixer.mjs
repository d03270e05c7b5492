// The singer's face on three.js's AnimationMixer, for bench/compositor.py --peer.
//
// Reads the workload (JSON, written by the Python bench from the same actor
// it composites) from the file named on the command line, and prints one JSON
// line per actor count: {"actors": N, "us_per_actor_frame": X}.
// Each actor is a mesh with one morph target per channel and its own mixer:
// looping clips for breathing, blinking and the emotion (NumberKeyframeTracks
// on morphTargetInfluences) and one clip per mouth shape; every new mouth
// shape is reset, played and cross-faded to from the previous one.
import { readFileSync } from 'node:fs';
import * as THREE from 'three';

const work = JSON.parse(readFileSync(process.argv[2], 'utf8'));
// "cpu": the process's CPU time over the counted frames instead of each frame's wall time summed.
const cpu = work.clock === 'cpu';

function clipOf(name, duration, tracks) {
  return new THREE.AnimationClip(name, duration, tracks.map(
    ([channel, times, values]) => new THREE.NumberKeyframeTrack(`.morphTargetInfluences[${channel}]`, times, values)));
}

const looping = work.loops.map((c) => clipOf(c.name, c.duration, c.tracks));
const shapes = work.shapes.map((c) => clipOf(c.name, c.duration, c.tracks));

function singer() {
  const geometry = new THREE.BufferGeometry();
  geometry.setAttribute('position', new THREE.Float32BufferAttribute([0, 0, 0], 3));
  geometry.morphAttributes.position = work.channels.map((name) => {
    const attribute = new THREE.Float32BufferAttribute([0, 0, 0], 3);
    attribute.name = name;
    return attribute;
  });
  const mesh = new THREE.Mesh(geometry);
  mesh.updateMorphTargets();
  const mixer = new THREE.AnimationMixer(mesh);
  for (const clip of looping) mixer.clipAction(clip).play();
  return { mesh, mixer, mouth: shapes.map((clip) => mixer.clipAction(clip)), current: null };
}

function measure(count) {
  const actors = Array.from({ length: count }, singer);
  const dt = 1 / work.fps;
  const frames = Math.round((work.warmup + work.seconds[count]) * work.fps);
  const nextShape = actors.map((_, i) => work.stagger * i);
  const shapeIndex = actors.map((_, i) => i % shapes.length);
  let elapsed = 0n;
  let counted = 0;
  let cpuBegan = null;
  for (let k = 0; k < frames; k++) {
    const t = k / work.fps;
    if (cpu && cpuBegan === null && t >= work.warmup) cpuBegan = process.cpuUsage();
    const began = process.hrtime.bigint();
    for (let i = 0; i < count; i++) {
      const actor = actors[i];
      while (nextShape[i] <= t) {
        const next = actor.mouth[shapeIndex[i]].reset().play();
        if (actor.current && actor.current !== next) actor.current.crossFadeTo(next, work.crossfade, false);
        actor.current = next;
        shapeIndex[i] = (shapeIndex[i] + 1) % shapes.length;
        nextShape[i] += work.syllable;
      }
      actor.mixer.update(dt);
    }
    const took = process.hrtime.bigint() - began;
    if (t >= work.warmup) {
      elapsed += took;
      counted += 1;
    }
  }
  let us = Number(elapsed) / 1e3;
  if (cpu) {
    const used = process.cpuUsage(cpuBegan);
    us = used.user + used.system;
  }
  // Read the result so nothing is optimised away.
  const check = actors.reduce((s, a) => s + a.mesh.morphTargetInfluences.reduce((x, y) => x + y, 0), 0);
  return { actors: count, us_per_actor_frame: us / counted / count, check };
}

for (const count of work.counts) console.log(JSON.stringify(measure(count)));
