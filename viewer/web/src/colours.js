// Colour maps of the viewer: a perceptual heat ramp (dark blue -> cyan -> yellow -> red, a
// compact version of Google's Turbo, Mikhailov 2019) for distances and deformation, and the
// contact blend (neutral grey -> red) for contact labels and weights.
import * as THREE from 'three';

const RAMP = [
  [0.0, [0.19, 0.07, 0.23]], [0.15, [0.27, 0.35, 0.85]], [0.3, [0.16, 0.67, 0.96]],
  [0.45, [0.15, 0.90, 0.68]], [0.6, [0.56, 0.98, 0.29]], [0.75, [0.95, 0.80, 0.20]],
  [0.9, [0.96, 0.42, 0.08]], [1.0, [0.64, 0.06, 0.01]],
];

export function heat(t, out) {
  const x = Math.min(1, Math.max(0, Number.isFinite(t) ? t : 0));
  let i = 1;
  while (i < RAMP.length - 1 && RAMP[i][0] < x) i++;
  const [t0, c0] = RAMP[i - 1];
  const [t1, c1] = RAMP[i];
  const a = (x - t0) / (t1 - t0);
  out[0] = c0[0] + a * (c1[0] - c0[0]);
  out[1] = c0[1] + a * (c1[1] - c0[1]);
  out[2] = c0[2] + a * (c1[2] - c0[2]);
  return out;
}

export function heatCss(t) {
  const c = heat(t, [0, 0, 0]);
  return `rgb(${Math.round(255 * c[0])}, ${Math.round(255 * c[1])}, ${Math.round(255 * c[2])})`;
}

export const BASE = { scan: [0.72, 0.74, 0.78], fit: [0.85, 0.68, 0.55], truth: [0.6, 0.8, 0.65] };
const CONTACT = [0.9, 0.12, 0.1];

// Per-vertex colours (Float32Array, 3 per vertex) of a mesh in the given mode.
//   contact:      weight w in [0, 1] (labels or smooth weights) blends base -> red; a mesh
//                 without labels is coloured by distance to the glass below 3 mm
//   distance:     z (metres above the glass top) over [0, range.distance_m]
//   deformation:  magnitude (metres) over [0, range.deformation_m]; base where there is none
export function vertexColours(mesh, mode, range) {
  const n = mesh.positions.length / 3;
  const colours = new Float32Array(3 * n);
  const base = BASE[mesh.kind];
  const c = [0, 0, 0];
  for (let i = 0; i < n; i++) {
    const z = mesh.positions[3 * i + 2];
    let rgb = base;
    if (mode === 'distance') {
      rgb = heat(z / range.distance_m, c);
    } else if (mode === 'deformation' && mesh.deformation) {
      rgb = heat(mesh.deformation[i] / range.deformation_m, c);
    } else if (mode === 'contact') {
      const w = mesh.contact ? mesh.contact[i] : Math.max(0, 1 - Math.max(z, 0) / 0.003);
      for (let k = 0; k < 3; k++) c[k] = base[k] + Math.min(1, w) * (CONTACT[k] - base[k]);
      rgb = c;
    }
    colours[3 * i] = rgb[0];
    colours[3 * i + 1] = rgb[1];
    colours[3 * i + 2] = rgb[2];
  }
  return colours;
}

export function legendGradient() {
  const stops = [];
  for (let i = 0; i <= 10; i++) stops.push(`${heatCss(i / 10)} ${i * 10}%`);
  return `linear-gradient(to right, ${stops.join(', ')})`;
}

export const contactCss = {
  base: new THREE.Color(...BASE.fit).getStyle(),
  contact: new THREE.Color(...CONTACT).getStyle(),
};
