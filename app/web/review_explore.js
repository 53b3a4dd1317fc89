// The explorable review's page script (app/explore.py writes its data): sliders over the grid
// of precomputed states swap the plots' curves, the metrics table (with the paper's values and
// each claim's verdict at that state), the reproduce line and the 3D pose track. The 3D is drawn
// here with WebGL from the shared meshes: each scale posed by its track, the module bent along
// its axis (the core's constant-curvature axis frame), offline.
(function () {
  "use strict";
  const D = JSON.parse(document.getElementById("scalejam-explore").textContent);
  const S = D.scene;
  const inflate = async (b64) => {
    const bin = Uint8Array.from(atob(b64), (c) => c.charCodeAt(0));
    const stream = new Blob([bin]).stream().pipeThrough(new DecompressionStream("deflate"));
    return new Response(stream).arrayBuffer();
  };
  // A pose track: per frame and side the module's bend (float32), then the scales' positions
  // and orientations (int16) and colours (uint8), block after block (app/explore.py _poses).
  const unpack = (b, n) => {
    const m = D.frames * 2;
    const bend = new Float32Array(b, 0, m * 2);
    const pos = new Int16Array(b, m * 8, m * n * 3);
    const q = new Int16Array(b, m * 8 + m * n * 6, m * n * 4);
    const rgb = new Uint8Array(b, m * 8 + m * n * 14, m * n * 3);
    return { bend, pos, q, rgb };
  };
  const tracks = new Map();
  const track = (i) => {
    if (!tracks.has(i)) {
      const n = D.geometries[D.states[i].geometry].n_scales;
      tracks.set(i, inflate(D.states[i].poses).then((b) => unpack(b, n)));
    }
    return tracks.get(i);
  };
  const fmt = (v, unit) => (v === null ? "\u2014" : typeof v === "boolean" ? (v ? "yes" : "no")
    : (Number(v.toPrecision(4)) + " " + (unit || "")).trim());

  // --- WebGL ----------------------------------------------------------------------------
  const canvas = document.getElementById("explore-3d");
  const gl = canvas.getContext("webgl", { antialias: true });
  const VS = "attribute vec3 p;attribute vec3 n;uniform mat4 M,V,P;varying vec3 vn;" +
    "void main(){vn=mat3(M)*n;gl_Position=P*V*M*vec4(p,1.0);}";
  const FS = "precision mediump float;uniform vec3 c;uniform float a;varying vec3 vn;" +
    "void main(){vec3 l=normalize(vec3(0.3,-0.8,0.6));float d=abs(dot(normalize(vn),l));" +
    "gl_FragColor=vec4(c*(0.35+0.65*d),a);}";
  const shader = (type, src) => {
    const s = gl.createShader(type);
    gl.shaderSource(s, src);
    gl.compileShader(s);
    return s;
  };
  const prog = gl.createProgram();
  gl.attachShader(prog, shader(gl.VERTEX_SHADER, VS));
  gl.attachShader(prog, shader(gl.FRAGMENT_SHADER, FS));
  gl.linkProgram(prog);
  gl.useProgram(prog);
  const U = {};
  for (const k of ["M", "V", "P", "c", "a"]) U[k] = gl.getUniformLocation(prog, k);
  const A = { p: gl.getAttribLocation(prog, "p"), n: gl.getAttribLocation(prog, "n") };

  // Flat-shaded triangles (position and normal per corner) from vertices and faces.
  const triangles = (v, f) => {
    const out = new Float32Array(f.length * 6);
    for (let t = 0; t < f.length; t += 3) {
      const i = f[t] * 3, j = f[t + 1] * 3, k = f[t + 2] * 3;
      const ux = v[j] - v[i], uy = v[j + 1] - v[i + 1], uz = v[j + 2] - v[i + 2];
      const wx = v[k] - v[i], wy = v[k + 1] - v[i + 1], wz = v[k + 2] - v[i + 2];
      const nx = uy * wz - uz * wy, ny = uz * wx - ux * wz, nz = ux * wy - uy * wx;
      const l = Math.hypot(nx, ny, nz) || 1;
      for (let c = 0; c < 3; c++) {
        const q = f[t + c] * 3, o = (t + c) * 6;
        out[o] = v[q]; out[o + 1] = v[q + 1]; out[o + 2] = v[q + 2];
        out[o + 3] = nx / l; out[o + 4] = ny / l; out[o + 5] = nz / l;
      }
    }
    return out;
  };
  const buffer = (data) => {
    const b = gl.createBuffer();
    gl.bindBuffer(gl.ARRAY_BUFFER, b);
    gl.bufferData(gl.ARRAY_BUFFER, data, gl.DYNAMIC_DRAW);
    return { b, count: data.length / 6 };
  };
  const draw = (m, M, color, alpha) => {
    gl.bindBuffer(gl.ARRAY_BUFFER, m.b);
    gl.enableVertexAttribArray(A.p);
    gl.enableVertexAttribArray(A.n);
    gl.vertexAttribPointer(A.p, 3, gl.FLOAT, false, 24, 0);
    gl.vertexAttribPointer(A.n, 3, gl.FLOAT, false, 24, 12);
    gl.uniformMatrix4fv(U.M, false, M);
    gl.uniform3fv(U.c, color);
    gl.uniform1f(U.a, alpha);
    gl.drawArrays(gl.TRIANGLES, 0, m.count);
  };
  const modelOf = (x, y, z, w, qx, qy, qz) => new Float32Array([
    1 - 2 * (qy * qy + qz * qz), 2 * (qx * qy + w * qz), 2 * (qx * qz - w * qy), 0,
    2 * (qx * qy - w * qz), 1 - 2 * (qx * qx + qz * qz), 2 * (qy * qz + w * qx), 0,
    2 * (qx * qz + w * qy), 2 * (qy * qz - w * qx), 1 - 2 * (qx * qx + qy * qy), 0,
    x, y, z, 1]);
  const lookAt = (e, t) => {
    const f = [t[0] - e[0], t[1] - e[1], t[2] - e[2]];
    const fl = Math.hypot(...f); f[0] /= fl; f[1] /= fl; f[2] /= fl;
    const s = [f[1], -f[0], 0]; const sl = Math.hypot(...s); s[0] /= sl; s[1] /= sl;
    const u = [s[1] * f[2] - s[2] * f[1], s[2] * f[0] - s[0] * f[2], s[0] * f[1] - s[1] * f[0]];
    const dot = (a) => a[0] * e[0] + a[1] * e[1] + a[2] * e[2];
    return new Float32Array([s[0], u[0], -f[0], 0, s[1], u[1], -f[1], 0, s[2], u[2], -f[2], 0,
      -dot(s), -dot(u), dot(f), 1]);
  };
  const perspective = (fov, aspect, near, far) => {
    const t = 1 / Math.tan(fov / 2);
    return new Float32Array([t / aspect, 0, 0, 0, 0, t, 0, 0, 0, 0, (far + near) / (near - far),
      -1, 0, 0, 2 * far * near / (near - far), 0]);
  };
  const disc = (r, z) => {
    const v = [0, 0, z], f = [];
    for (let k = 0; k <= 48; k++) v.push(r * Math.cos(k * Math.PI / 24), r * Math.sin(k * Math.PI / 24), z);
    for (let k = 1; k <= 48; k++) f.push(0, k, k + 1);
    return buffer(triangles(v, f));
  };

  // The meshes of each geometry (one, unless a geometry parameter is explored), made once.
  const meshes = new Map();
  const meshesOf = (g) => {
    if (!meshes.has(g)) {
      const G = D.geometries[g];
      meshes.set(g, (async () => {
        const sv = new Float32Array(await inflate(G.scale.v));
        const sf = new Uint32Array(await inflate(G.scale.f));
        const m = { G, scale: buffer(triangles(sv, sf)), base: disc(G.base_radius, -0.0007),
          rest: null, faces: null, bent: [null, null] };
        if (G.module) {
          m.rest = new Float32Array(await inflate(G.module.v));
          m.faces = new Uint32Array(await inflate(G.module.f));
        }
        return m;
      })());
    }
    return meshes.get(g);
  };

  // The module's rest vertices along the bent axis: p(s) + x N(s) + y B(s), s = z
  // (scalejam_core.geometry.frames.axis_frame).
  const bend = (moduleRest, moduleFaces, length, theta) => {
    const v = new Float32Array(moduleRest.length);
    const kappa = theta / length;
    for (let i = 0; i < v.length; i += 3) {
      const x = moduleRest[i], y = moduleRest[i + 1], s = moduleRest[i + 2];
      const ks = kappa * s;
      const px = Math.abs(ks) < 1e-9 ? 0 : (1 - Math.cos(ks)) / kappa;
      const pz = Math.abs(ks) < 1e-9 ? s : Math.sin(ks) / kappa;
      v[i] = px + x * Math.cos(ks); v[i + 1] = y; v[i + 2] = pz - x * Math.sin(ks);
    }
    return triangles(v, moduleFaces);
  };

  const view = { state: 0, frame: 0, playing: true, shown: null };
  const render = (track, mesh) => {
    const w = canvas.clientWidth, h = canvas.clientHeight;
    if (canvas.width !== w || canvas.height !== h) { canvas.width = w; canvas.height = h; }
    gl.viewport(0, 0, w, h);
    gl.clearColor(1, 1, 1, 1);
    gl.clear(gl.COLOR_BUFFER_BIT | gl.DEPTH_BUFFER_BIT);
    gl.enable(gl.DEPTH_TEST);
    gl.uniformMatrix4fv(U.V, false, lookAt(S.camera.position, S.camera.look_at));
    gl.uniformMatrix4fv(U.P, false, perspective(S.camera.fov, w / h, 0.005, 5));
    const G = mesh.G, n = G.n_scales, pu = G.position_unit, qu = G.quaternion_unit;
    const transparent = [];
    for (let side = 0; side < 2; side++) {
      const dx = (side === 0 ? -0.5 : 0.5) * G.offset;
      const r = view.frame * 2 + side;
      draw(mesh.base, modelOf(dx, 0, 0, 1, 0, 0, 0), S.base_colors[side], 1);
      for (let k = 0; k < n; k++) {
        const p = (r * n + k) * 3, q = (r * n + k) * 4;
        draw(mesh.scale, modelOf(dx + track.pos[p] * pu, track.pos[p + 1] * pu,
          track.pos[p + 2] * pu, track.q[q] * qu, track.q[q + 1] * qu, track.q[q + 2] * qu,
          track.q[q + 3] * qu), [track.rgb[p] / 255, track.rgb[p + 1] / 255,
          track.rgb[p + 2] / 255], 1);
      }
      if (mesh.rest) {
        const tri = bend(mesh.rest, mesh.faces, track.bend[r * 2], track.bend[r * 2 + 1]);
        if (!mesh.bent[side]) mesh.bent[side] = buffer(tri);
        gl.bindBuffer(gl.ARRAY_BUFFER, mesh.bent[side].b);
        gl.bufferData(gl.ARRAY_BUFFER, tri, gl.DYNAMIC_DRAW);
        transparent.push([mesh.bent[side], modelOf(dx, 0, 0, 1, 0, 0, 0)]);
      }
    }
    gl.enable(gl.BLEND);
    gl.blendFunc(gl.SRC_ALPHA, gl.ONE_MINUS_SRC_ALPHA);
    gl.depthMask(false);
    for (const [m, M] of transparent) draw(m, M, S.module_color, 0.55);
    gl.depthMask(true);
    gl.disable(gl.BLEND);
    const r = view.frame * 2;  // what was drawn (the jammed side), for a reader of the page
    view.shown = { state: view.state, geometry: D.states[view.state].geometry,
      frame: view.frame, axis_length: track.bend[r * 2],
      bending_angle: track.bend[r * 2 + 1],
      first_scale: Array.from(track.pos.slice(r * n * 3, r * n * 3 + 3), (v) => v * pu),
      colors: Array.from(track.rgb.slice(r * n * 3, (r + 1) * n * 3)) };
    canvas.dataset.shown = view.state + ":" + view.frame;
  };
  const redraw = async () => {
    const want = view.state;
    const [poses, mesh] = await Promise.all([track(want), meshesOf(D.states[want].geometry)]);
    if (want === view.state) render(poses, mesh);
  };
  let last = null;
  const tick = (t) => {
    if (view.playing) {
      if (last === null) last = t;
      const f = Math.floor((t - last) / 1000 / S.cycle_seconds * D.frames) % D.frames;
      if (f !== view.frame) { view.frame = f; redraw(); }
    }
    requestAnimationFrame(tick);
  };

  // --- sliders --------------------------------------------------------------------------
  const sliders = D.axes.map((_, k) => document.getElementById("explore-axis-" + k));
  const index = () => sliders.reduce((i, el, k) => i * D.axes[k].values.length + Number(el.value), 0);
  const apply = () => {
    const i = index(), st = D.states[i];
    D.axes.forEach((ax, k) => {
      document.getElementById("explore-value-" + k).textContent = String(st.values[k]);
    });
    D.plots.forEach((div, j) => {
      const ks = D.changing[j];
      if (!ks.length) return;
      const tr = st.traces[j];
      Plotly.restyle(div, { x: tr.map((t) => t[0]), y: tr.map((t) => t[1]),
        name: tr.map((t) => t[2]) }, ks);
    });
    document.getElementById("explore-metrics").innerHTML = "";
    const body = document.getElementById("explore-metrics");
    for (const [label, unit, jam, unj, ratio, hasRatio] of st.metrics) {
      const tr = document.createElement("tr");
      // the paper's figure for this metric, its source and the claim's verdict at this state
      const paper = D.paper.flatMap(([n, rows, value, source], k) => (rows.includes(label)
        ? ["#" + n + " " + value + " (" + source + "): " + st.verdicts[k]] : [])).join("; ");
      for (const text of [label + (unit ? " [" + unit + "]" : ""), fmt(jam), fmt(unj),
        hasRatio ? fmt(ratio) : "", paper]) {
        const td = document.createElement("td");
        td.textContent = text;
        tr.appendChild(td);
      }
      body.appendChild(tr);
    }
    document.getElementById("explore-warnings").textContent = st.warnings.join(" ");
    document.getElementById("explore-command").textContent = st.command;
    document.getElementById("explore-copy").textContent = "Copy";
    view.state = i;
    redraw();
  };
  sliders.forEach((el) => el.addEventListener("input", apply));
  document.getElementById("explore-copy").addEventListener("click", () => {
    const code = document.getElementById("explore-command");
    const done = () => { document.getElementById("explore-copy").textContent = "Copied"; };
    const select = () => {  // file:// may refuse the clipboard API: copy the selection
      const range = document.createRange();
      range.selectNodeContents(code);
      const sel = window.getSelection(); sel.removeAllRanges(); sel.addRange(range);
      if (document.execCommand("copy")) done();
    };
    if (navigator.clipboard) navigator.clipboard.writeText(code.textContent).then(done, select);
    else select();
  });
  const play = document.getElementById("explore-play");
  play.addEventListener("click", () => {
    view.playing = !view.playing; last = null;
    play.textContent = view.playing ? "Pause" : "Play";
  });
  const scrub = document.getElementById("explore-frame");
  scrub.addEventListener("input", () => {
    view.playing = false; play.textContent = "Play";
    view.frame = Number(scrub.value); redraw();
  });
  window.scalejamExplore = { view, redraw, apply };
  apply();
  requestAnimationFrame(tick);
})();
