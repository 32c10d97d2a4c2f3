// The 3D view of report.html: model.glb (embedded by model.js as base64,
// since a page opened from disk may not fetch files beside it), orbit
// controls, and a module picked in the view or in a table selected in both.
//
// build.rs bundles this file with three.js into one classic script that
// report.html loads from its folder; nothing is fetched from a network.
//
// The page calls `swarmcastViewer(canvas, glbBase64, onPick)`; the viewer
// calls `onPick(nodeName)` when a module is clicked in the view, and
// returns `{ select(nodeName), selected(), screenPosition(nodeName) }`.

import * as THREE from 'three';
import { GLTFLoader } from 'three/examples/jsm/loaders/GLTFLoader.js';
import { OrbitControls } from 'three/examples/jsm/controls/OrbitControls.js';

function decodeBase64(text) {
  const raw = atob(text);
  const bytes = new Uint8Array(raw.length);
  for (let i = 0; i < raw.length; i++) bytes[i] = raw.charCodeAt(i);
  return bytes.buffer;
}

window.swarmcastViewer = function (canvas, glbBase64, onPick) {
  const renderer = new THREE.WebGLRenderer({ canvas, antialias: true, preserveDrawingBuffer: true });
  renderer.setPixelRatio(window.devicePixelRatio || 1);
  const scene = new THREE.Scene();
  scene.background = new THREE.Color(0xf4f4f2);
  scene.add(new THREE.HemisphereLight(0xffffff, 0x8d8d8d, 2.2));
  const sun = new THREE.DirectionalLight(0xffffff, 1.6);
  sun.position.set(3, 10, 6);
  scene.add(sun);
  const camera = new THREE.PerspectiveCamera(40, 1, 0.05, 1000);
  const controls = new OrbitControls(camera, canvas);
  const modules = new Map(); // node name → mesh
  let selected = null;
  const highlight = new THREE.Color(0xffd400);

  function resize() {
    const w = canvas.clientWidth || 800;
    const h = canvas.clientHeight || 500;
    renderer.setSize(w, h, false);
    camera.aspect = w / h;
    camera.updateProjectionMatrix();
  }

  function render() {
    resize();
    controls.update();
    renderer.render(scene, camera);
  }

  function select(name) {
    if (selected) selected.material.emissive.setHex(0x000000);
    selected = modules.get(name) || null;
    if (selected) selected.material.emissive.copy(highlight);
    render();
  }

  const ready = new Promise((resolve, reject) => {
    new GLTFLoader().parse(
      decodeBase64(glbBase64),
      '',
      (gltf) => {
        scene.add(gltf.scene);
        gltf.scene.traverse((o) => {
          if (o.isMesh && o.userData.element !== undefined) {
            // Each module its own material, so one can be lit up alone.
            // Keyed by its extras: three.js strips the '/' of node names.
            o.material = o.material.clone();
            o.userData.node = `${o.userData.element}/module_${o.userData.module}`;
            modules.set(o.userData.node, o);
          }
        });
        // The whole model in view: its bounding sphere inside the
        // narrower of the two fields of view.
        const sphere = new THREE.Box3().setFromObject(gltf.scene).getBoundingSphere(new THREE.Sphere());
        const radius = sphere.radius || 1;
        resize();
        const vertical = THREE.MathUtils.degToRad(camera.fov);
        const horizontal = 2 * Math.atan(Math.tan(vertical / 2) * camera.aspect);
        const distance = (1.05 * radius) / Math.sin(Math.min(vertical, horizontal) / 2);
        controls.target.copy(sphere.center);
        camera.position.copy(sphere.center).add(new THREE.Vector3(0.6, 0.5, 0.8).normalize().multiplyScalar(distance));
        camera.near = distance / 100;
        camera.far = distance * 10;
        render();
        resolve();
      },
      reject,
    );
  });

  controls.addEventListener('change', () => renderer.render(scene, camera));
  window.addEventListener('resize', render);

  // A click (not a drag) picks the module under the pointer.
  const raycaster = new THREE.Raycaster();
  let down = null;
  canvas.addEventListener('pointerdown', (e) => (down = [e.clientX, e.clientY]));
  canvas.addEventListener('pointerup', (e) => {
    if (!down || Math.hypot(e.clientX - down[0], e.clientY - down[1]) > 4) return;
    const r = canvas.getBoundingClientRect();
    const pointer = new THREE.Vector2(((e.clientX - r.left) / r.width) * 2 - 1, -((e.clientY - r.top) / r.height) * 2 + 1);
    raycaster.setFromCamera(pointer, camera);
    const hit = raycaster.intersectObjects([...modules.values()], false)[0];
    const name = hit ? hit.object.userData.node : null;
    select(name);
    onPick(name);
  });

  return {
    ready,
    select,
    selected: () => (selected ? selected.userData.node : null),
    // Where a module's centre is on the page, CSS pixels (for tests and
    // for scrolling a picked row into view).
    screenPosition(name) {
      const mesh = modules.get(name);
      if (!mesh) return null;
      const p = new THREE.Box3().setFromObject(mesh).getCenter(new THREE.Vector3()).project(camera);
      const r = canvas.getBoundingClientRect();
      return [r.left + ((p.x + 1) / 2) * r.width, r.top + ((1 - p.y) / 2) * r.height];
    },
  };
};
