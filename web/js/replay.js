// A trial replayed on a canvas: shepherds, active and passive elements in distinct colours,
// the goal object and region, each shepherd's sensor cone coloured by its reading, and a
// scale bar in cm. The view holds every body of every frame.
const KIND_COLOUR = { shepherd: '#0072B2', active: '#D55E00', passive: '#009E73' };
const READING_COLOUR = ['#999999', '#E69F00', '#56B4E9', '#CC79A7'];  // I = 0, 1 (element), 2 (goal), 3 (both)

export class Replay {
  constructor(canvas, trajectory, onFrame) {
    this.canvas = canvas;
    this.t = trajectory;
    this.onFrame = onFrame;
    this.frame = 0;
    this.playing = false;
    this.speed = 10;  // simulated seconds per wall second
    this.last = null;
    this.acc = 0;
    this.fit();
    // how many (frame, body) pairs fall off the canvas: 0 once fitted
    let off = 0;
    this.t.frames.forEach((f, k) => f.poses.forEach((_, i) => { if (!this.onCanvas(k, i)) off++; }));
    canvas.dataset.offCanvas = off;
    this.draw();
  }

  fit() {
    // the view holds the goal region and every body of every frame, with a margin
    let r = this.t.goal_region_radius * 1.2;
    const gx = this.t.goal.x, gy = this.t.goal.y, margin = this.t.radius * 2 + 5;
    for (const f of this.t.frames)
      for (const [x, y] of f.poses) r = Math.max(r, Math.abs(x - gx) + margin, Math.abs(y - gy) + margin);
    this.half = r;
  }

  // whether body i of frame f lies wholly on the canvas
  onCanvas(f, i) {
    const c = this.canvas, s = Math.min(c.width, c.height) / (2 * this.half);
    const [x, y] = this.t.frames[f].poses[i];
    const X = c.width / 2 + (x - this.t.goal.x) * s, Y = c.height / 2 - (y - this.t.goal.y) * s, R = this.t.radius * s;
    return X - R >= 0 && X + R <= c.width && Y - R >= 0 && Y + R <= c.height;
  }

  // a round length of about a fifth of the view, in cm
  scaleBarCm() {
    const target = (2 * this.half) / 5;
    const p = 10 ** Math.floor(Math.log10(target));
    return [1, 2, 5, 10].map((k) => k * p).filter((v) => v <= target).pop();
  }

  insideFraction(frame) {
    const f = this.t.frames[frame];
    let n = 0, inside = 0;
    f.poses.forEach(([x, y], i) => {
      if (this.t.kinds[i] === 'shepherd') return;
      n++;
      if (Math.hypot(x - this.t.goal.x, y - this.t.goal.y) <= this.t.goal_region_radius) inside++;
    });
    return n ? inside / n : 0;
  }

  draw() {
    const c = this.canvas, g = c.getContext('2d');
    const s = Math.min(c.width, c.height) / (2 * this.half);
    const X = (x) => c.width / 2 + (x - this.t.goal.x) * s, Y = (y) => c.height / 2 - (y - this.t.goal.y) * s;
    g.clearRect(0, 0, c.width, c.height);
    g.fillStyle = '#eef5fb';
    g.beginPath(); g.arc(X(this.t.goal.x), Y(this.t.goal.y), this.t.goal_region_radius * s, 0, 2 * Math.PI); g.fill();
    g.fillStyle = '#444';
    g.beginPath(); g.arc(X(this.t.goal.x), Y(this.t.goal.y), this.t.goal.radius * s, 0, 2 * Math.PI); g.fill();
    const f = this.t.frames[this.frame];
    let shepherd = 0;
    f.poses.forEach(([x, y, h], i) => {
      const kind = this.t.kinds[i];
      if (kind === 'shepherd') {
        const reading = f.readings[shepherd++] ?? 0;
        // the sensor's cone (a ray when its half-angle is 0) out to the edge of the view
        const half = ((this.t.sensor_half_angle ?? 2.5) * Math.PI) / 180, reach = 4 * this.half;
        g.strokeStyle = READING_COLOUR[reading];
        g.fillStyle = `${READING_COLOUR[reading]}40`;
        g.lineWidth = 1;
        g.beginPath();
        g.moveTo(X(x), Y(y));
        g.lineTo(X(x + Math.cos(h - half) * reach), Y(y + Math.sin(h - half) * reach));
        g.lineTo(X(x + Math.cos(h + half) * reach), Y(y + Math.sin(h + half) * reach));
        g.closePath();
        if (half > 0) g.fill();
        g.stroke();
      }
      g.fillStyle = KIND_COLOUR[kind];
      g.beginPath(); g.arc(X(x), Y(y), Math.max(2, this.t.radius * s), 0, 2 * Math.PI); g.fill();
      g.strokeStyle = '#fff';
      g.beginPath(); g.moveTo(X(x), Y(y)); g.lineTo(X(x + Math.cos(h) * this.t.radius), Y(y + Math.sin(h) * this.t.radius)); g.stroke();
    });
    // the scale bar, bottom left
    const cm = this.scaleBarCm(), px = cm * s;
    g.strokeStyle = '#1b1b1b'; g.fillStyle = '#1b1b1b'; g.lineWidth = 3;
    g.beginPath(); g.moveTo(12, c.height - 14); g.lineTo(12 + px, c.height - 14); g.stroke();
    g.font = '13px system-ui, sans-serif';
    g.fillText(`${cm} cm`, 12, c.height - 22);
    this.scaleBar = { cm, px };
    this.onFrame?.(this.frame, f.t, this.insideFraction(this.frame));
  }

  seek(frame) {
    this.frame = Math.max(0, Math.min(this.t.frames.length - 1, frame));
    this.draw();
  }

  // plays on from this frame (from the start again once at the end); onEnd is told when
  // it reaches the last frame
  play() {
    if (this.playing) return;
    if (this.frame >= this.t.frames.length - 1) this.seek(0);
    this.playing = true;
    this.last = null;
    const step = (now) => {
      if (!this.playing) return;
      if (this.last != null) this.acc += ((now - this.last) / 1000) * this.speed;
      this.last = now;
      const dt = this.t.dt;
      if (this.acc >= dt) {
        const n = Math.floor(this.acc / dt);
        this.acc -= n * dt;
        if (this.frame + n >= this.t.frames.length - 1) {
          this.seek(this.t.frames.length - 1);
          this.pause();
          this.onEnd?.();
          return;
        }
        this.seek(this.frame + n);
      }
      requestAnimationFrame(step);
    };
    requestAnimationFrame(step);
  }

  pause() { this.playing = false; }
}
