// The three.js scene of the viewer in the world frame of footscan (metres, +z up, origin at the
// centre of the glass top surface): the glass plate, the rig's camera frustums, and the frame's
// meshes (scan, fitted surface, simulator truth) with per-vertex colours.
import * as THREE from 'three';
import { OrbitControls } from 'three/examples/jsm/controls/OrbitControls.js';
import { vertexColours } from './colours.js';

const FRUSTUM_DEPTH_M = 0.06;

export class ViewerScene {
  constructor(canvas) {
    this.renderer = new THREE.WebGLRenderer({ canvas, antialias: true, preserveDrawingBuffer: true });
    this.renderer.setPixelRatio(Math.min(window.devicePixelRatio || 1, 2));
    this.renderer.setClearColor(0x15181d, 1);
    this.scene = new THREE.Scene();
    this.camera = new THREE.PerspectiveCamera(40, 1, 0.005, 20);
    this.camera.up.set(0, 0, 1);
    this.controls = new OrbitControls(this.camera, canvas);
    this.controls.enableDamping = false;
    this.scene.add(new THREE.HemisphereLight(0xffffff, 0x444a55, 1.4));
    const sun = new THREE.DirectionalLight(0xffffff, 1.6);
    sun.position.set(0.4, -0.6, 1.0);
    this.scene.add(sun);
    const under = new THREE.DirectionalLight(0xffffff, 0.6);
    under.position.set(-0.3, 0.4, -1.0);
    this.scene.add(under);
    this.rigGroup = new THREE.Group();
    this.glassGroup = new THREE.Group();
    this.meshGroup = new THREE.Group();
    this.scene.add(this.rigGroup, this.glassGroup, this.meshGroup);
    this.meshes = {};  // kind -> THREE.Mesh
    this.home = { target: new THREE.Vector3(0, 0, 0.04), position: new THREE.Vector3(0.25, -0.45, 0.3) };
    this.resetView();
  }

  resize(width, height) {
    this.renderer.setSize(width, height, false);
    this.camera.aspect = width / Math.max(1, height);
    this.camera.updateProjectionMatrix();
  }

  render() {
    this.controls.update();
    this.renderer.render(this.scene, this.camera);
  }

  resetView() {
    this.camera.position.copy(this.home.position);
    this.controls.target.copy(this.home.target);
    this.controls.update();
  }

  // Looks at the current target from under the glass (as the cameras below do), keeping the
  // distance; slightly off the vertical so the orbit controls keep +z as up.
  viewFromBelow() {
    const distance = this.camera.position.distanceTo(this.controls.target);
    const direction = new THREE.Vector3(0.02, -0.12, -1).normalize();
    this.camera.position.copy(this.controls.target).addScaledVector(direction, distance);
    this.controls.update();
  }

  // Looks at a bounding box from the front-left above, as a person beside the rig does.
  frame(box) {
    if (box.isEmpty()) return;
    const centre = box.getCenter(new THREE.Vector3());
    const size = box.getSize(new THREE.Vector3()).length();
    const distance = (0.75 * size) / Math.tan((this.camera.fov * Math.PI) / 360);
    const direction = new THREE.Vector3(0.45, -0.75, 0.5).normalize();
    this.home = { target: centre, position: centre.clone().addScaledVector(direction, distance) };
    this.resetView();
  }

  setGlass(plate) {
    this.glassGroup.clear();
    if (!plate) return;
    const [sx, sy] = plate.size_m;
    const t = plate.thickness_m;
    const geometry = new THREE.BoxGeometry(sx, sy, t);
    const material = new THREE.MeshStandardMaterial({
      color: 0x9fd8ff, transparent: true, opacity: 0.18, roughness: 0.1, depthWrite: false,
    });
    const slab = new THREE.Mesh(geometry, material);
    const edges = new THREE.LineSegments(new THREE.EdgesGeometry(geometry),
      new THREE.LineBasicMaterial({ color: 0x7fc4f0, transparent: true, opacity: 0.7 }));
    const n = new THREE.Vector3(...plate.normal).normalize();
    const holder = new THREE.Group();
    holder.add(slab, edges);
    holder.quaternion.setFromUnitVectors(new THREE.Vector3(0, 0, 1), n);
    holder.position.copy(n.clone().multiplyScalar(plate.offset_m - t / 2));
    this.glassGroup.add(holder);
  }

  // One frustum per rig camera: centre C = -R^T t, image corners back-projected through the
  // pinhole (distortion ignored) to FRUSTUM_DEPTH_M; above the glass blue, below orange.
  setCameras(cameras) {
    this.rigGroup.clear();
    for (const cam of cameras || []) {
      const [qx, qy, qz, qw] = cam.cam_from_world.rotation_xyzw;
      const camFromWorld = new THREE.Quaternion(qx, qy, qz, qw);
      const worldFromCam = camFromWorld.clone().invert();
      const t = new THREE.Vector3(...cam.cam_from_world.translation_m);
      const centre = t.clone().applyQuaternion(worldFromCam).multiplyScalar(-1);
      const { fx, fy, cx, cy } = cam.intrinsics;
      const [w, h] = cam.image_size;
      const corners = [[-0.5, -0.5], [w - 0.5, -0.5], [w - 0.5, h - 0.5], [-0.5, h - 0.5]].map(([u, v]) =>
        new THREE.Vector3((u - cx) / fx, (v - cy) / fy, 1).multiplyScalar(FRUSTUM_DEPTH_M)
          .applyQuaternion(worldFromCam).add(centre));
      const points = [];
      for (let i = 0; i < 4; i++) points.push(centre, corners[i], corners[i], corners[(i + 1) % 4]);
      const up = corners[0].clone().lerp(corners[1], 0.5);  // the image's top edge: a tick
      points.push(up, up.clone().lerp(centre, -0.15));
      const geometry = new THREE.BufferGeometry().setFromPoints(points);
      const colour = cam.role === 'below' ? 0xff9a3c : 0x4fa3ff;
      const lines = new THREE.LineSegments(geometry, new THREE.LineBasicMaterial({ color: colour }));
      lines.name = cam.name;
      this.rigGroup.add(lines);
    }
  }

  // meshes: {kind: {kind, positions, triangles, contact?, deformation?}}; kinds not given are
  // removed. Geometry is rebuilt per frame (the meshes change topology between frames).
  setMeshes(meshes, mode, range, visible) {
    for (const kind of Object.keys(this.meshes)) {
      if (!meshes[kind]) this.removeMesh(kind);
    }
    for (const [kind, data] of Object.entries(meshes)) {
      this.removeMesh(kind);
      const geometry = new THREE.BufferGeometry();
      geometry.setAttribute('position', new THREE.BufferAttribute(data.positions, 3));
      geometry.setIndex(new THREE.BufferAttribute(data.triangles, 1));
      geometry.setAttribute('color', new THREE.BufferAttribute(vertexColours(data, mode, range), 3));
      geometry.computeVertexNormals();
      geometry.computeBoundingBox();
      const material = new THREE.MeshStandardMaterial({
        vertexColors: true, side: THREE.DoubleSide, roughness: 0.75, metalness: 0.0,
        transparent: kind === 'fit', opacity: kind === 'fit' ? 0.85 : 1.0,
      });
      const mesh = new THREE.Mesh(geometry, material);
      mesh.userData = data;
      mesh.visible = visible[kind] !== false;
      this.meshes[kind] = mesh;
      this.meshGroup.add(mesh);
    }
  }

  recolour(mode, range) {
    for (const mesh of Object.values(this.meshes)) {
      mesh.geometry.setAttribute('color',
        new THREE.BufferAttribute(vertexColours(mesh.userData, mode, range), 3));
    }
  }

  setVisible(kind, on) {
    if (kind === 'cameras') this.rigGroup.visible = on;
    else if (kind === 'glass') this.glassGroup.visible = on;
    else if (this.meshes[kind]) this.meshes[kind].visible = on;
  }

  meshBox() {
    const box = new THREE.Box3();
    for (const mesh of Object.values(this.meshes)) box.union(mesh.geometry.boundingBox);
    return box;
  }

  removeMesh(kind) {
    const mesh = this.meshes[kind];
    if (!mesh) return;
    this.meshGroup.remove(mesh);
    mesh.geometry.dispose();
    mesh.material.dispose();
    delete this.meshes[kind];
  }
}
