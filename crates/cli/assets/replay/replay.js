// slung replay: draws a recorded eval (payload, links, quads, gates, path) with three.js.
// Data: the JSON of the element #slung-data; each episode's frames are base64 little-endian
// 16-bit integers, `values_per_frame = 7 (n + 1)` a frame (frame k is the sample at k * dt):
//   [payload x y z qw qx qy qz, then per quad: x y z qw qx qy qz]
// with positions in counts of `position_step` metres from `position_origin` (world frame,
// z up) and quaternion components (body -> world) in counts of 1 / `quaternion_scale`.
// They are decoded into `stride = 8 + 7 n` floats a frame: [t, then the same in metres and
// unit quaternions].
// Test hook: window.slungReplay; with the URL hash #selftest the page checks itself and writes
// the result as JSON into <pre id="selftest">.
(function () {
  'use strict';
  const data = JSON.parse(document.getElementById('slung-data').textContent);
  const n = data.n;
  const packed = data.values_per_frame;
  if (packed !== 7 * (n + 1)) throw new Error('replay data: ' + packed + ' values a frame do not fit n = ' + n);
  const stride = 8 + 7 * n;
  const BG = 0xf4f6f8;

  function decode(b64) {
    const bin = atob(b64);
    const bytes = new Uint8Array(bin.length);
    for (let i = 0; i < bin.length; i++) bytes[i] = bin.charCodeAt(i);
    const view = new DataView(bytes.buffer);
    const frames = bytes.length / (2 * packed);
    const o = data.position_origin, step = data.position_step, qs = data.quaternion_scale;
    const f = new Float32Array(frames * stride);
    for (let k = 0; k < frames; k++) {
      f[k * stride] = k * data.dt;
      for (let b = 0; b <= n; b++) {
        const src = 2 * (k * packed + 7 * b), dst = k * stride + 1 + 7 * b;
        for (let j = 0; j < 3; j++) f[dst + j] = o[j] + step * view.getInt16(src + 2 * j, true);
        const q = [0, 1, 2, 3].map(function (j) { return view.getInt16(src + 6 + 2 * j, true) / qs; });
        const norm = Math.hypot(q[0], q[1], q[2], q[3]) || 1;
        for (let j = 0; j < 4; j++) f[dst + 3 + j] = q[j] / norm;
      }
    }
    return f;
  }
  const episodes = data.episodes.map(function (e) {
    const f = decode(e.data);
    return Object.assign({}, e, { f: f, frames: f.length / stride });
  });

  // --- scene ---------------------------------------------------------------------------
  const view = document.getElementById('view');
  const renderer = new THREE.WebGLRenderer({ antialias: true, preserveDrawingBuffer: true });
  renderer.setPixelRatio(window.devicePixelRatio || 1);
  view.appendChild(renderer.domElement);
  const scene = new THREE.Scene();
  scene.background = new THREE.Color(BG);
  const camera = new THREE.PerspectiveCamera(50, 1, 0.05, 1000);
  camera.up.set(0, 0, 1);
  const controls = new THREE.OrbitControls(camera, renderer.domElement);
  controls.enableDamping = false;
  scene.add(new THREE.AmbientLight(0xffffff, 1.2));
  const sun = new THREE.DirectionalLight(0xffffff, 1.8);
  sun.position.set(-5, -8, 20);
  scene.add(sun);

  const arena = data.arena;
  const span = Math.max(arena[1][0] - arena[0][0], arena[1][1] - arena[0][1]);
  const grid = new THREE.GridHelper(span, Math.round(span), 0x9aa3ad, 0xd3d8de);
  grid.rotation.x = Math.PI / 2;
  grid.position.set((arena[0][0] + arena[1][0]) / 2, (arena[0][1] + arena[1][1]) / 2, arena[0][2]);
  scene.add(grid);

  const v3 = function (a) { return new THREE.Vector3(a[0], a[1], a[2]); };
  const gateMat = new THREE.MeshStandardMaterial({ color: 0x2f3b48, roughness: 0.7 });
  data.gates.forEach(function (g) {
    const frame = new THREE.Group();
    const hw = g.half[0], hh = g.half[1], b = g.frame, depth = 0.05;
    const bars = [
      [depth, 2 * (hw + b), b, 0, 0, hh + b / 2],
      [depth, 2 * (hw + b), b, 0, 0, -hh - b / 2],
      [depth, b, 2 * hh, 0, hw + b / 2, 0],
      [depth, b, 2 * hh, 0, -hw - b / 2, 0],
    ];
    bars.forEach(function (s) {
      const m = new THREE.Mesh(new THREE.BoxGeometry(s[0], s[1], s[2]), gateMat);
      m.position.set(s[3], s[4], s[5]);
      frame.add(m);
    });
    const basis = new THREE.Matrix4().makeBasis(v3(g.normal), v3(g.across), v3(g.up));
    frame.quaternion.setFromRotationMatrix(basis);
    frame.position.copy(v3(g.centre));
    scene.add(frame);
  });
  if (data.goal) {
    const goal = new THREE.Mesh(new THREE.SphereGeometry(0.06, 16, 12),
      new THREE.MeshBasicMaterial({ color: 0xd62728 }));
    goal.position.copy(v3(data.goal));
    scene.add(goal);
  }

  const payload = new THREE.Mesh(new THREE.SphereGeometry(data.payload_radius, 24, 16),
    new THREE.MeshBasicMaterial({ color: 0xff7f0e }));
  scene.add(payload);
  const quadColours = [0x1f77b4, 0x2ca02c, 0x9467bd, 0x8c564b, 0xe377c2, 0x17becf];
  const quads = [];
  const arm = data.arm_length;
  for (let i = 0; i < n; i++) {
    const q = new THREE.Group();
    const mat = new THREE.MeshStandardMaterial({ color: quadColours[i % quadColours.length] });
    [Math.PI / 4, -Math.PI / 4].forEach(function (a) {
      const bar = new THREE.Mesh(new THREE.BoxGeometry(2 * arm, 0.025, 0.02), mat);
      bar.rotation.z = a;
      q.add(bar);
    });
    const d = arm / Math.SQRT2;
    [[d, -d], [-d, d], [d, d], [-d, -d]].forEach(function (p) {
      const rotor = new THREE.Mesh(new THREE.CylinderGeometry(0.065, 0.065, 0.01, 20), mat);
      rotor.rotation.x = Math.PI / 2;
      rotor.position.set(p[0], p[1], 0.015);
      q.add(rotor);
    });
    const nose = new THREE.Mesh(new THREE.BoxGeometry(0.6 * arm, 0.03, 0.03),
      new THREE.MeshBasicMaterial({ color: 0xd62728 }));
    nose.position.set(0.6 * arm, 0, 0.02);
    q.add(nose);
    scene.add(q);
    quads.push(q);
  }
  const linkGeom = new THREE.BufferGeometry();
  const linkPos = new Float32Array(6 * n);
  linkGeom.setAttribute('position', new THREE.BufferAttribute(linkPos, 3).setUsage(THREE.DynamicDrawUsage));
  const links = new THREE.LineSegments(linkGeom, new THREE.LineBasicMaterial({ color: 0x333333 }));
  links.frustumCulled = false;
  scene.add(links);
  let path = null;

  // --- state -----------------------------------------------------------------------------
  let ep = episodes[0];
  let time = 0;
  let playing = false;
  let speed = 1;
  const tmpQa = new THREE.Quaternion(), tmpQb = new THREE.Quaternion();

  function frameTime(k) { return ep.f[k * stride]; }
  function duration() { return frameTime(ep.frames - 1) - frameTime(0); }
  function vecAt(k, off) {
    const o = k * stride + off;
    return new THREE.Vector3(ep.f[o], ep.f[o + 1], ep.f[o + 2]);
  }
  function quatAt(k, off, out) {
    const o = k * stride + off;
    return out.set(ep.f[o + 1], ep.f[o + 2], ep.f[o + 3], ep.f[o]);
  }
  // Pose at time t: linear interpolation of positions, slerp of attitudes between frames.
  function poseAt(t) {
    const t0 = frameTime(0);
    let x = Math.min(Math.max((t - t0) / data.dt, 0), ep.frames - 1);
    // Within 1e-6 of a frame, show that frame exactly (the ends of the slider included).
    if (Math.abs(x - Math.round(x)) < 1e-6) x = Math.round(x);
    const k = Math.min(Math.floor(x), ep.frames - 1);
    const k1 = Math.min(k + 1, ep.frames - 1);
    const a = x - k;
    const lerp = function (off) { return vecAt(k, off).lerp(vecAt(k1, off), a); };
    const slerp = function (off) {
      return quatAt(k, off, new THREE.Quaternion()).slerp(quatAt(k1, off, tmpQb), a);
    };
    const pose = { payload: lerp(1), payloadQ: slerp(4), quads: [] };
    for (let i = 0; i < n; i++) {
      const off = 8 + 7 * i;
      pose.quads.push({ p: lerp(off), q: slerp(off + 3) });
    }
    return pose;
  }

  function buildPath() {
    if (path) { scene.remove(path); path.geometry.dispose(); }
    const pos = new Float32Array(3 * ep.frames);
    const col = new Float32Array(3 * ep.frames);
    const speeds = [];
    for (let k = 0; k < ep.frames; k++) {
      const p = vecAt(k, 1);
      pos.set([p.x, p.y, p.z], 3 * k);
      speeds.push(k > 0 ? p.distanceTo(vecAt(k - 1, 1)) / data.dt : 0);
    }
    // Colour scale up to the 95th percentile of the speed (spikes do not wash it out).
    const sorted = speeds.slice().sort(function (a, b) { return a - b; });
    const vmax = Math.max(sorted[Math.floor(0.95 * (sorted.length - 1))], 1e-6);
    const slow = new THREE.Color(0x2166ac), fast = new THREE.Color(0xb2182b), c = new THREE.Color();
    for (let k = 0; k < ep.frames; k++) {
      c.copy(slow).lerp(fast, Math.min(speeds[k] / vmax, 1));
      col.set([c.r, c.g, c.b], 3 * k);
    }
    const g = new THREE.BufferGeometry();
    g.setAttribute('position', new THREE.BufferAttribute(pos, 3));
    g.setAttribute('color', new THREE.BufferAttribute(col, 3));
    path = new THREE.Line(g, new THREE.LineBasicMaterial({ vertexColors: true }));
    scene.add(path);
  }

  function frameCamera() {
    const lo = new THREE.Vector3(Infinity, Infinity, Infinity);
    const hi = new THREE.Vector3(-Infinity, -Infinity, -Infinity);
    for (let k = 0; k < ep.frames; k++) { const p = vecAt(k, 1); lo.min(p); hi.max(p); }
    data.gates.forEach(function (g) { const p = v3(g.centre); lo.min(p); hi.max(p); });
    const centre = lo.clone().add(hi).multiplyScalar(0.5);
    const r = Math.max(hi.clone().sub(lo).length() / 2, 1.5);
    controls.target.copy(centre);
    camera.position.copy(centre).add(new THREE.Vector3(-0.55, -1.0, 0.75).normalize().multiplyScalar(1.9 * r));
    camera.near = r / 200; camera.far = r * 50;
    camera.updateProjectionMatrix();
    controls.update();
  }

  let follow = false;
  function apply() {
    const pose = poseAt(frameTime(0) + time);
    if (follow) {
      const shift = pose.payload.clone().sub(controls.target);
      controls.target.add(shift);
      camera.position.add(shift);
    }
    payload.position.copy(pose.payload);
    for (let i = 0; i < n; i++) {
      quads[i].position.copy(pose.quads[i].p);
      quads[i].quaternion.copy(pose.quads[i].q);
      linkPos.set([pose.payload.x, pose.payload.y, pose.payload.z,
        pose.quads[i].p.x, pose.quads[i].p.y, pose.quads[i].p.z], 6 * i);
    }
    linkGeom.attributes.position.needsUpdate = true;
    slider.value = String(Math.round(time / data.dt));
    clock.textContent = 't = ' + (frameTime(0) + time).toFixed(2) + ' s / ' + duration().toFixed(2) + ' s';
  }

  function resize() {
    const w = view.clientWidth || window.innerWidth, h = view.clientHeight || window.innerHeight;
    renderer.setSize(w, h);
    camera.aspect = w / h;
    camera.updateProjectionMatrix();
  }

  // Puts the camera `d` metres from its target, keeping its direction.
  function setDistance(d) {
    camera.position.sub(controls.target).setLength(d).add(controls.target);
    controls.update();
  }

  function render() { controls.update(); renderer.render(scene, camera); }

  // --- controls --------------------------------------------------------------------------
  const playBtn = document.getElementById('play');
  const speedSel = document.getElementById('speed');
  const slider = document.getElementById('scrub');
  const epSel = document.getElementById('episode');
  const followBox = document.getElementById('follow');
  const clock = document.getElementById('clock');
  episodes.forEach(function (e, i) {
    const o = document.createElement('option');
    o.value = String(i); o.textContent = e.label;
    epSel.appendChild(o);
  });

  function setPlaying(p) { playing = p; playBtn.textContent = p ? 'pause' : 'play'; }
  function seek(t) { time = Math.min(Math.max(t, 0), duration()); apply(); }
  function select(i) {
    ep = episodes[i];
    epSel.value = String(i);
    slider.max = String(ep.frames - 1);
    buildPath();
    frameCamera();
    seek(0);
  }
  playBtn.addEventListener('click', function () {
    if (!playing && time >= duration()) seek(0);
    setPlaying(!playing);
  });
  speedSel.addEventListener('change', function () { speed = parseFloat(speedSel.value); });
  slider.addEventListener('input', function () {
    setPlaying(false);
    seek(parseInt(slider.value, 10) * data.dt);
  });
  epSel.addEventListener('change', function () { setPlaying(false); select(parseInt(epSel.value, 10)); });
  followBox.addEventListener('change', function () { follow = followBox.checked; apply(); });
  window.addEventListener('resize', resize);

  let last = null;
  function loop(now) {
    if (last !== null && playing) {
      time += (now - last) / 1000 * speed;
      if (time >= duration()) { time = duration(); setPlaying(false); }
      apply();
    }
    last = now;
    render();
    requestAnimationFrame(loop);
  }

  function screenOf(p) {
    const v = p.clone().project(camera);
    const w = renderer.domElement.clientWidth, h = renderer.domElement.clientHeight;
    return { x: (v.x + 1) / 2 * w, y: (1 - v.y) / 2 * h };
  }
  function lastPayloadPosition() {
    const p = vecAt(ep.frames - 1, 1);
    return [p.x, p.y, p.z];
  }

  resize();
  select(0);
  render();

  window.slungReplay = {
    ready: true,
    episodes: episodes.map(function (e) { return e.episode; }),
    episode: function () { return ep.episode; },
    select: select,
    seek: seek,
    time: function () { return time; },
    duration: duration,
    render: render,
    background: BG,
    payloadPosition: function () { return payload.position.toArray(); },
    lastPayloadPosition: lastPayloadPosition,
    // Payload centre in CSS pixels from the canvas's top left.
    payloadScreenPosition: function () { return screenOf(payload.position); },
  };

  // --- self-test (#selftest) -------------------------------------------------------------
  function pixelAt(p) {
    const gl = renderer.getContext();
    const r = renderer.getPixelRatio();
    const px = new Uint8Array(4);
    gl.readPixels(Math.round(p.x * r), Math.round(gl.drawingBufferHeight - p.y * r), 1, 1,
      gl.RGBA, gl.UNSIGNED_BYTE, px);
    return Array.from(px.slice(0, 3));
  }
  function selftest() {
    const bg = [(BG >> 16) & 255, (BG >> 8) & 255, BG & 255];
    const differs = function (px) {
      return Math.abs(px[0] - bg[0]) + Math.abs(px[1] - bg[1]) + Math.abs(px[2] - bg[2]) > 30;
    };
    const out = { ok: false, background: bg, episode: ep.episode, positionStep: data.position_step };
    try {
      // Follow the payload from 4 m, so it is large on the screen.
      follow = true; followBox.checked = true;
      seek(0);
      setDistance(4);
      render();
      const s0 = screenOf(payload.position);
      out.start = { screen: s0, pixel: pixelAt(s0) };
      // Scrub as a user does: the slider to its end.
      slider.value = slider.max;
      slider.dispatchEvent(new Event('input'));
      render();
      const s1 = screenOf(payload.position);
      out.end = {
        screen: s1, pixel: pixelAt(s1), time: time, duration: duration(),
        shown: payload.position.toArray(), last: lastPayloadPosition(),
      };
      const gap = Math.hypot(out.end.shown[0] - out.end.last[0], out.end.shown[1] - out.end.last[1],
        out.end.shown[2] - out.end.last[2]);
      out.end.gap = gap;
      out.ok = differs(out.start.pixel) && differs(out.end.pixel) && gap < 1e-6 && !playing;
    } catch (e) {
      out.exception = String(e && e.stack || e);
    }
    out.viewport = [window.innerWidth, window.innerHeight];
    out.errors = window.slungErrors.slice();
    let pre = document.getElementById('selftest');
    if (!pre) {
      pre = document.createElement('pre');
      pre.id = 'selftest';
      document.body.appendChild(pre);
    }
    pre.textContent = JSON.stringify(out);
  }
  // URL hash: #selftest, or view options for screenshots: #episode=K&t=SECONDS&follow&distance=M
  const hash = window.location.hash.replace(/^#/, '');
  if (hash === 'selftest') {
    // Once the page is laid out (0.2 s after load), and again after any resize, so the result
    // describes what the window shows. (Timers, not animation frames: a headless browser
    // need not produce frames.)
    const later = function () { setTimeout(selftest, 200); };
    if (document.readyState === 'complete') later(); else window.addEventListener('load', later);
    window.addEventListener('resize', later);
  } else if (hash) {
    const opt = {};
    hash.split('&').forEach(function (kv) { const p = kv.split('='); opt[p[0]] = p[1] === undefined ? '' : p[1]; });
    if (opt.episode !== undefined) select(Math.min(Math.max(parseInt(opt.episode, 10) || 0, 0), episodes.length - 1));
    if (opt.follow !== undefined) { follow = true; followBox.checked = true; }
    if (opt.t !== undefined) seek(parseFloat(opt.t) || 0);
    if (opt.distance !== undefined) setDistance(parseFloat(opt.distance) || 4);
  }
  requestAnimationFrame(loop);
})();
