// Playback of the sequence as a video player does it: a current frame, play/pause at a speed
// relative to the recording's time stamps, stepping, seeking. A frame is shown only once its
// meshes are loaded; while playing, the clock waits for the next frame instead of skipping it,
// so every frame is shown (a slow link plays in slow motion rather than dropping frames).

export class Player {
  constructor(frames, frameRateHz, { load, show, onState }) {
    this.frames = frames;
    this.frameRateHz = frameRateHz || 60;
    this.load = load;      // index -> Promise of the frame's data
    this.show = show;      // (index, data) -> void
    this.onState = onState;
    this.index = 0;
    this.playing = false;
    this.loop = false;
    this.speed = 1;
    this.clock = 0;        // seconds of sequence time since the current frame was shown
    this.pending = null;   // index being loaded for display
    this.lastTick = null;
  }

  get count() { return this.frames.length; }

  // Seconds of recording between frame i and i + 1.
  interval(i) {
    const a = this.frames[i], b = this.frames[i + 1];
    const dt = a && b ? b.time_s - a.time_s : 0;
    return dt > 0 && dt < 10 ? dt : 1 / this.frameRateHz;
  }

  async seek(index) {
    const target = Math.max(0, Math.min(this.count - 1, Math.round(index)));
    this.pending = target;
    const data = await this.load(target);
    if (this.pending !== target) return;  // a later seek won
    this.pending = null;
    this.index = target;
    this.clock = 0;
    this.show(target, data);
    this.onState(this);
  }

  step(delta) {
    this.pause();
    return this.seek(this.index + delta);
  }

  play() {
    if (this.count === 0) return;
    if (this.index >= this.count - 1 && !this.loop) this.seek(0);
    this.playing = true;
    this.lastTick = null;
    this.onState(this);
  }

  pause() {
    this.playing = false;
    this.onState(this);
  }

  toggle() { return this.playing ? this.pause() : this.play(); }

  // Called every animation frame with the page's clock (ms).
  tick(nowMs) {
    const elapsed = this.lastTick === null ? 0 : (nowMs - this.lastTick) / 1000;
    this.lastTick = nowMs;
    if (!this.playing || this.pending !== null) return;
    this.clock += elapsed * this.speed;
    if (this.clock < this.interval(this.index)) return;
    if (this.index + 1 < this.count) {
      this.seek(this.index + 1);
    } else if (this.loop) {
      this.seek(0);
    } else {
      this.pause();
    }
  }
}
