// The footscan 4D viewer page: loads /api/sequence, then the frames (/api/frame/N) as they are
// shown, and plays them. Everything it needs is in this bundle (three.js included): the page
// fetches nothing but the local API. State for tests: #frame-counter ("12 / 30") and
// window.footscanViewer.
import { ViewerScene } from './scene.js';
import { Player } from './player.js';
import { decodeFramePayload } from './payload.js';
import { legendGradient, contactCss } from './colours.js';

const $ = (id) => document.getElementById(id);
const MODES = ['contact', 'distance', 'deformation', 'plain'];
const CACHE_FRAMES = 48;

const state = {
  sequence: null,
  mode: 'contact',
  range: { distance_m: 0.02, deformation_m: 0.002 },
  visible: { scan: true, fit: true, truth: false, cameras: true, glass: true },
  cache: new Map(),  // index -> Promise of {header, meshes}
  framed: false,
  errors: [],
};

async function fetchJson(url) {
  const response = await fetch(url);
  if (!response.ok) throw new Error(`${url}: HTTP ${response.status}`);
  return response.json();
}

function meshesOf(payload) {
  const { header, arrays } = payload;
  const meshes = {};
  for (const kind of ['scan', 'fit', 'truth']) {
    if (!arrays[`${kind}.positions`]) continue;
    meshes[kind] = {
      kind,
      positions: arrays[`${kind}.positions`],
      triangles: arrays[`${kind}.triangles`],
      contact: arrays[`${kind}.contact`] || null,
      deformation: arrays[`${kind}.deformation`] || null,
    };
  }
  return { header, meshes };
}

function loadFrame(index) {
  if (!state.cache.has(index)) {
    const promise = fetch(`api/frame/${index}`).then(async (response) => {
      if (!response.ok) throw new Error(`frame ${index}: HTTP ${response.status} ${await response.text()}`);
      return meshesOf(decodeFramePayload(await response.arrayBuffer()));
    });
    promise.catch(() => state.cache.delete(index));
    state.cache.set(index, promise);
    while (state.cache.size > CACHE_FRAMES) state.cache.delete(state.cache.keys().next().value);
  }
  return state.cache.get(index);
}

const mm = (m) => (Number.isFinite(m) ? (1000 * m).toFixed(1) : '–');

function showMeasurements(frame) {
  const m = frame.measurements || {};
  const r = frame.residuals || {};
  const rows = [
    ['frameset', frame.frameset],
    ['scan', frame.recon_status],
    ['fit', frame.fit_status],
    ['foot length', `${mm(m.foot_length_m)} mm`],
    ['ball width', `${mm(m.ball_width_m)} mm`],
    ['heel width', `${mm(m.heel_width_m)} mm`],
    ['ball girth', `${mm(m.ball_girth_m)} mm`],
    ['arch height', `${mm(m.arch_height_m)} mm`],
    ['arch height index', Number.isFinite(m.arch_height_index) ? m.arch_height_index.toFixed(3) : '–'],
    ['contact vertices', frame.contact_vertices ?? '–'],
    ['scan to fit rms', `${mm(r.scan_to_model_rms_m)} mm`],
  ];
  if (frame.truth) rows.push(['load (truth)', `${(100 * frame.truth.load_fraction).toFixed(0)} %`]);
  $('measurements').innerHTML = '<table>' + rows.map(([k, v]) =>
    `<tr><td>${k}</td><td class="v" data-key="${k}">${v}</td></tr>`).join('') + '</table>';
}

function showLegend() {
  const legend = $('legend');
  if (state.mode === 'contact') {
    legend.innerHTML = `<b>contact</b><div class="bar" style="background: linear-gradient(to right,
      ${contactCss.base}, ${contactCss.contact})"></div><div class="ticks"><span>free</span>
      <span>on the glass</span></div><small>scan: within 3 mm of the glass</small>`;
  } else if (state.mode === 'plain') {
    legend.innerHTML = '<b>plain</b>';
  } else {
    const distance = state.mode === 'distance';
    const top = distance ? state.range.distance_m : state.range.deformation_m;
    const note = !distance && !state.sequence.has_deformation
      ? `<br><small>no deformation: ${state.sequence.deformation_note || 'not a simulated session'}</small>` : '';
    legend.innerHTML = `<b>${distance ? 'distance to the glass' : 'deformation (truth)'}</b>
      <div class="bar" style="background: ${legendGradient()}"></div>
      <div class="ticks"><span>0</span><span>${mm(top / 2)}</span><span>${mm(top)} mm</span></div>${note}`;
  }
}

function updateControls(player) {
  const n = player.count;
  $('frame-counter').textContent = `${n ? player.index + 1 : 0} / ${n}`;
  $('timeline').max = String(Math.max(0, n - 1));
  $('timeline').value = String(player.index);
  $('play').textContent = player.playing ? '❚❚' : '▶';
  const frame = state.sequence.frames[player.index];
  if (frame) $('frame-time').textContent = `t = ${frame.time_s.toFixed(3)} s`;
  window.footscanViewer.frameIndex = player.index;
  window.footscanViewer.playing = player.playing;
}

function setMode(mode, scene) {
  state.mode = mode;
  $('colour-mode').value = mode;
  scene.recolour(state.mode, state.range);
  showLegend();
}

function bindUi(scene, player) {
  for (const kind of Object.keys(state.visible)) {
    const box = $(`show-${kind}`);
    box.checked = state.visible[kind];
    box.addEventListener('change', () => {
      state.visible[kind] = box.checked;
      scene.setVisible(kind, box.checked);
    });
  }
  const toggle = (kind) => { $(`show-${kind}`).click(); };
  $('colour-mode').addEventListener('change', (e) => setMode(e.target.value, scene));
  $('speed').addEventListener('change', (e) => { player.speed = Number(e.target.value); });
  $('loop').addEventListener('change', (e) => { player.loop = e.target.checked; });
  $('play').addEventListener('click', () => player.toggle());
  $('prev').addEventListener('click', () => player.step(-1));
  $('next').addEventListener('click', () => player.step(1));
  $('first').addEventListener('click', () => { player.pause(); player.seek(0); });
  $('last').addEventListener('click', () => { player.pause(); player.seek(player.count - 1); });
  $('timeline').addEventListener('input', (e) => { player.pause(); player.seek(Number(e.target.value)); });
  $('help-button').addEventListener('click', () => $('help').classList.toggle('open'));
  const speeds = [...$('speed').options].map((o) => Number(o.value));
  const changeSpeed = (delta) => {
    const i = Math.max(0, Math.min(speeds.length - 1, speeds.indexOf(player.speed) + delta));
    player.speed = speeds[i];
    $('speed').value = String(speeds[i]);
  };
  const keys = {
    ' ': () => player.toggle(), k: () => player.toggle(),
    ArrowLeft: () => player.step(-1), ArrowRight: () => player.step(1),
    ',': () => player.step(-1), '.': () => player.step(1),
    j: () => player.step(-10), l: () => player.step(10),
    Home: () => { player.pause(); player.seek(0); },
    End: () => { player.pause(); player.seek(player.count - 1); },
    '[': () => changeSpeed(-1), ']': () => changeSpeed(1),
    s: () => toggle('scan'), f: () => toggle('fit'), t: () => toggle('truth'),
    c: () => toggle('cameras'), g: () => toggle('glass'),
    m: () => setMode(MODES[(MODES.indexOf(state.mode) + 1) % MODES.length], scene),
    r: () => scene.resetView(),
    b: () => scene.viewFromBelow(),
    '?': () => $('help').classList.toggle('open'),
    Escape: () => $('help').classList.remove('open'),
  };
  window.addEventListener('keydown', (e) => {
    if (e.ctrlKey || e.metaKey || e.altKey || e.target.tagName === 'SELECT') return;
    const key = e.key.length === 1 ? e.key.toLowerCase() : e.key;
    if (key >= '0' && key <= '9' && player.count > 0) {
      player.pause();
      player.seek(Math.floor((Number(key) / 10) * player.count));
      e.preventDefault();
      return;
    }
    const action = keys[key] || keys[e.key];
    if (!action) return;
    e.preventDefault();
    if (e.target.blur) e.target.blur();  // keep Space from also pressing a focused button
    action();
  });
}

function showFrame(scene, index, data) {
  const frame = state.sequence.frames[index];
  const maxDeformation = data.header.truth?.max_deformation_m;
  if (maxDeformation > state.range.deformation_m) {
    state.range.deformation_m = Math.ceil(maxDeformation * 1000) / 1000;
    showLegend();
  }
  scene.setMeshes(data.meshes, state.mode, state.range, state.visible);
  if (!state.framed && Object.keys(data.meshes).length) {
    scene.frame(scene.meshBox());
    state.framed = true;
  }
  showMeasurements(frame);
  const missing = ['scan', 'fit'].filter((k) => !data.meshes[k]);
  $('status').textContent = missing.length ? `frame ${index + 1}: no ${missing.join(', no ')}` : '';
  window.footscanViewer.shownFrames += 1;
}

async function main() {
  window.footscanViewer = { ready: false, frameIndex: 0, numFrames: 0, playing: false, shownFrames: 0, errors: state.errors };
  const scene = new ViewerScene($('canvas'));
  const stage = $('stage');
  const resize = () => scene.resize(stage.clientWidth, stage.clientHeight);
  new ResizeObserver(resize).observe(stage);
  resize();
  state.sequence = await fetchJson('api/sequence');
  const sequence = state.sequence;
  window.footscanViewer.numFrames = sequence.num_frames;
  if (sequence.rig) {
    scene.setGlass(sequence.rig.plate);
    scene.setCameras(sequence.rig.cameras);
  }
  state.visible.truth = !sequence.frames.some((f) => f.has_scan) && sequence.frames.some((f) => f.has_truth);
  if (sequence.has_deformation) $('show-truth').parentElement.title = 'simulator truth (deformation colouring)';
  const player = new Player(sequence.frames, sequence.frame_rate_hz, {
    load: (i) => {
      const data = loadFrame(i);
      if (i + 1 < sequence.num_frames) loadFrame(i + 1);  // prefetch the next frame
      return data;
    },
    show: (i, data) => showFrame(scene, i, data),
    onState: updateControls,
  });
  bindUi(scene, player);
  showLegend();
  window.footscanViewer.player = player;
  await player.seek(0);
  window.footscanViewer.ready = true;
  const loop = (now) => {
    player.tick(now);
    scene.render();
    requestAnimationFrame(loop);
  };
  requestAnimationFrame(loop);
}

main().catch((error) => {
  console.error(error);
  state.errors.push(String(error));
  $('status').textContent = `error: ${error.message}`;
});
