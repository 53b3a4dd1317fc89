// scalejam explorer: what the page does that viser's client does not.
//
// Sent once per tab by app/page.py through viser's RunJavascriptMessage (the channel viser
// itself uses for plotly.js), so it runs on the explorer's own origin under its CSP. It:
//   * commits typed values on Enter or on leaving the box, never keystroke by keystroke and
//     never on a timer (viser's boxes send every keystroke, and a server reply to a value
//     typed halfway would rewrite the box under the cursor); text a number box cannot hold
//     ("0.3.1", "abc") is named in a message and never sent;
//   * finds widgets by the ids the server sends (``scalejam.ids``), never by label text;
//   * reports the tab's link query, its WebGL renderer and a per-tab id to the server, and
//     its window's width whenever that changes (the server re-fits the panels' layout);
//   * on viser's one-panel phone layout, puts the results' section before the controls and
//     the 3D's middle above the sheet;
//   * keeps the address bar's query equal to the scenario, so a reload restores it;
//   * reports a slider held and let go (a software renderer's 3D waits for the release),
//     and each publish's plots painted (a software renderer's 3D waits for them);
//   * draws the 3D at a lower resolution on a software renderer, unless asked for quality;
//   * brings a result tab to the front when the server asks (arm mode: the "Arm" tab);
//   * greys out the controls another tab presents with (presenter mode: app/presenter.py);
//   * reports its first plot drawn (the collapsed folders' controls mount then: app/lazy.py);
//   * names the tab, copies links, gives Ctrl+Z / Ctrl+Shift+Z to Undo / Redo;
//   * makes folders reachable by Tab, labels sliders for screen readers, raises contrast.
// Everything is idempotent: a second copy of this script does nothing.
(() => {
  if (window.scalejam) return;
  const PREFIX = "viser-user:"; // viser's localStorage namespace (client.local_storage)

  // --- typed values: held while the box has focus, committed on Enter or on leaving it -----
  // The server names its controls' ids once (``scalejam.ids``); a box is found from its own
  // <label for=id> or the slider's id, never from its label text or a component's class.
  const ids = { boxes: new Map(), undo: "", redo: "", mapCell: "", width: "", held: "",
                painted: "", ready: "" }; // boxes: id -> kind
  const send = Worker.prototype.postMessage;
  let transport = null; // viser's websocket worker (the first worker that sends a message)
  const post = (uuid, value) => {
    if (transport !== null) {
      send.call(transport, { type: "send",
                             message: { type: "GuiUpdateMessage", uuid, updates: { value } } });
    }
  };
  const idOf = (el) => { // the id of the control an <input> belongs to
    if (!el || el.tagName !== "INPUT" || el.type === "hidden") return "";
    const known = el.dataset.scalejamId;
    if (known && ids.boxes.has(known)) return known;
    let a = el;
    for (let i = 0; i < 6 && a; i++) {
      a = a.parentElement;
      if (!a) break;
      const found = new Set();
      for (const e of a.querySelectorAll("label[for], [id]")) {
        const id = e.htmlFor || e.id;
        if (ids.boxes.has(id)) found.add(id);
      }
      if (found.size > 1) break;
      if (found.size === 1) {
        el.dataset.scalejamId = [...found][0];
        return el.dataset.scalejamId;
      }
    }
    return "";
  };
  const inputOf = (uuid) => { // the <input> of a control, from its id
    let a = document.getElementById(uuid) ||
      document.querySelector(`label[for="${CSS.escape(uuid)}"]`);
    for (let i = 0; i < 6 && a; i++) {
      const inp = a.querySelector && a.querySelector("input:not([type=hidden])");
      if (inp && idOf(inp) === uuid) return inp;
      a = a.parentElement;
    }
    return null;
  };
  const kindOf = (el) => ids.boxes.get(idOf(el)) || "";
  const boxOf = (el) => kindOf(el) !== "";
  const numberBoxOf = (el) => kindOf(el) === "number";
  // The box being edited: {input, uuid, kind, before (the text in force), typed (the user
  // changed it since the last commit), bad (text the box refused to take, or "")}.
  let editing = null;
  let keystrokes = 0; // keys typed into any box (a pending selection gives way to typing)
  Worker.prototype.postMessage = function (data, transfer) {
    const m = data && data.type === "send" ? data.message : null;
    if (m) {
      const first = transport !== this; // a new connection (viser reconnects with a new worker)
      transport = this;
      if (first) {
        this.addEventListener("message", incoming); // (viser's own handler is onmessage)
        queueMicrotask(reportWidth); // a width the page could not send yet
      }
    }
    if (m && m.type === "GuiUpdateMessage" && editing && editing.uuid === m.uuid) {
      return undefined; // the box's own keystrokes: its commit sends the value
    }
    return transfer === undefined ? send.call(this, data) : send.call(this, data, transfer);
  };
  const setNative = Object.getOwnPropertyDescriptor(HTMLInputElement.prototype, "value").set;
  const tip = document.createElement("div");
  tip.setAttribute("role", "status");
  tip.dataset.scalejamTip = "1";
  tip.style.cssText =
    "position:fixed;z-index:10000;display:none;max-width:18rem;padding:4px 8px;" +
    "font:12px sans-serif;background:#212529;color:#fff;border-radius:4px;pointer-events:none";
  let tipFor = null; // the box the tip is about; it goes when that box is typed in or left
  const showTip = (el, text) => {
    const r = el.getBoundingClientRect();
    tip.textContent = text;
    tip.style.left = `${Math.max(4, r.left - 120)}px`;
    tip.style.top = `${r.bottom + 4}px`;
    tip.style.display = "block";
    tipFor = el;
  };
  const hideTip = () => {
    tip.style.display = "none";
    tipFor = null;
  };
  const show = (input, text) => { // put text in a box as if typed (the box's own state follows)
    setNative.call(input, text);
    input.dispatchEvent(new Event("input", { bubbles: true }));
  };
  const NUMBER = /^[-+]?(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?$/;
  const PARTIAL = /^[-+]?\d*\.?\d*$/; // what a number box may hold while it is typed
  // A printable key in a number box: the text it would make, if the box cannot take it.
  const refusedText = (input, key) => {
    const v = input.value;
    const a = input.selectionStart ?? v.length;
    const b = input.selectionEnd ?? v.length;
    const next = v.slice(0, a) + key + v.slice(b);
    return PARTIAL.test(next) ? "" : next;
  };
  const commit = (ed) => {
    const input = ed.input;
    if (ed.bad) { // the box never held what was typed: say what it was, keep the value in force
      showTip(input, `Not a number: "${ed.bad}". The value in force (${ed.before}) stays.`);
      ed.bad = "";
      ed.typed = false;
      show(input, ed.before);
      input.select();
      return;
    }
    if (!ed.typed) return;
    ed.typed = false;
    const text = input.value.trim();
    if (ed.kind === "number" && text === "") {
      show(input, ed.before);
      showTip(input, "Empty: the previous value is kept.");
      return;
    }
    const value = ed.kind === "number" ? Number(text) : input.value;
    if (ed.kind === "number" && !Number.isFinite(value)) return;
    ed.before = input.value;
    post(ed.uuid, value);
  };
  document.addEventListener("focusin", (e) => {
    const kind = kindOf(e.target);
    if (!kind) return;
    if (editing && editing.input !== e.target) commit(editing);
    editing = { input: e.target, uuid: idOf(e.target), kind, before: e.target.value,
                typed: false, bad: "" };
  }, true);
  document.addEventListener("keydown", (e) => {
    const ed = editing && editing.input === e.target ? editing : null;
    if (!ed) return;
    if (e.key === "Enter") {
      if (expo && expo.box === e.target) {
        exponent(e);
        return;
      }
      commit(ed);
      return;
    }
    if (e.key === "Escape" && !expo) { // back to the value in force
      ed.bad = "";
      ed.typed = false;
      show(e.target, ed.before);
      hideTip();
      return;
    }
    const printable = e.key.length === 1 && !e.ctrlKey && !e.metaKey && !e.altKey;
    if (!printable && e.key !== "Backspace" && e.key !== "Delete") return;
    keystrokes += 1;
    ed.typed = true;
    if (tipFor === e.target && !expo) hideTip();
    if (ed.kind !== "number") return;
    if (expo || ((e.key === "e" || e.key === "E") && !ed.bad)) {
      exponent(e);
      return;
    }
    if (ed.bad) { // the typed text is not a number: collect it, so the message can name it
      e.preventDefault();
      if (e.key === "Backspace" || e.key === "Delete") {
        ed.bad = ed.bad.slice(0, -1);
        if (PARTIAL.test(ed.bad)) ed.bad = "";
      } else {
        ed.bad += e.key;
      }
      if (ed.bad) showTip(e.target, `Not a number: "${ed.bad}" (Backspace or Escape)`);
      else hideTip();
      return;
    }
    if (printable) {
      const bad = refusedText(e.target, e.key);
      if (bad) {
        e.preventDefault();
        ed.bad = bad;
        showTip(e.target, `Not a number: "${bad}" (Backspace or Escape)`);
      }
    }
  }, true);
  // Scientific notation in number boxes. The box drops an "e" ("1e3" became 13), so from the
  // "e" on the keys are collected here and shown ("1e3 = 1000, Enter applies"); Enter puts
  // the value into the box as a plain decimal and commits it; Escape or leaving the box drops
  // the exponent and keeps what the box shows.
  let expo = null; // {box, mantissa, exp}
  const decimal = (v) => {
    if (v === 0 || !Number.isFinite(v)) return String(v);
    const places = Math.min(20, Math.max(0, 7 - Math.floor(Math.log10(Math.abs(v)))));
    return v.toFixed(places).replace(/\.?0+$/, "");
  };
  const expoText = () => {
    const v = Number(`${expo.mantissa}e${expo.exp}`);
    const tail = Number.isFinite(v) && expo.exp.replace(/[-+]/, "") !== ""
      ? ` = ${decimal(v)}; Enter applies it` : ": type the exponent";
    return `${expo.mantissa}e${expo.exp}${tail}`;
  };
  function exponent(e) {
    const box = e.target;
    if (expo && expo.box !== box) expo = null;
    if (!expo) {
      if ((e.key === "e" || e.key === "E") && /^-?\d*\.?\d+$/.test(box.value.trim())) {
        e.preventDefault();
        expo = { box, mantissa: box.value.trim(), exp: "" };
        showTip(box, expoText());
      }
      return;
    }
    if (/^\d$/.test(e.key) || ((e.key === "-" || e.key === "+") && expo.exp === "")) {
      expo.exp += e.key;
    } else if (e.key === "Backspace") {
      if (expo.exp === "") expo = null;
      else expo.exp = expo.exp.slice(0, -1);
    } else if (e.key === "Escape") {
      expo = null;
    } else if (e.key === "Enter") {
      const v = Number(`${expo.mantissa}e${expo.exp}`);
      expo = null;
      hideTip();
      if (Number.isFinite(v) && editing && editing.input === box) {
        show(box, decimal(v));
        editing.typed = true;
        commit(editing);
      }
      return;
    } else if (e.key.length === 1) {
      const bad = `${expo.mantissa}e${expo.exp}${e.key}`;
      expo = null;
      if (editing && editing.input === box) editing.bad = bad;
      e.preventDefault();
      showTip(box, `Not a number: "${bad}" (Backspace or Escape)`);
      return;
    } else {
      return;
    }
    e.preventDefault();
    if (expo) showTip(box, expoText());
    else hideTip();
  }
  const waiting = new Set(); // boxes whose blur waits for the slider to have room
  document.addEventListener("focusout", (e) => {
    if (expo && expo.box === e.target) expo = null;
    if (tipFor === e.target && tip.textContent.startsWith("Not a number") && !editing?.bad) {
      hideTip();
    }
    const ed = editing && editing.input === e.target ? editing : null;
    if (!ed) return;
    commit(ed);
    editing = null;
    // On blur the box clamps a typed value to the slider's ends; the server decides about
    // ranges (it widens the slider, or refuses and says why). So a value beyond the ends keeps its blur from the box until
    // the slider has room for it, or the server has put the value in force back.
    if (ed.kind === "number" && outOfRange(e.target)) {
      e.stopPropagation();
      waiting.add(e.target);
    }
  }, true);
  const rangeOf = (input) => {
    let a = input;
    for (let i = 0; i < 4 && a; i++) {
      a = a.parentElement;
      const thumb = a && a.querySelector("[role=slider]");
      if (thumb) {
        return [Number(thumb.getAttribute("aria-valuemin")),
                Number(thumb.getAttribute("aria-valuemax"))];
      }
    }
    return null;
  };
  const outOfRange = (input) => {
    const r = rangeOf(input);
    const v = Number(input.value);
    return r !== null && Number.isFinite(v) && (v < r[0] || v > r[1]);
  };
  const release = () => { // the slider moved its ends, or the server restored a value
    for (const input of [...waiting]) {
      if (!input.isConnected) {
        waiting.delete(input);
      } else if (!outOfRange(input)) {
        waiting.delete(input);
        if (document.activeElement !== input) {
          input.dispatchEvent(new FocusEvent("focusout", { bubbles: true }));
        }
      }
    }
  };
  // After a refusal the server has put the value in force back: once the box shows it,
  // select it, so that the next key replaces it (unless the user has typed since).
  const selectRestored = (uuid, text) => {
    const start = keystrokes;
    let frames = 0;
    const step = () => {
      const input = inputOf(uuid);
      const shows = input && (kindOf(input) === "number"
        ? Number(input.value) === Number(text) : input.value === text);
      if (shows) {
        release();
        if (editing && editing.input === input) editing.before = input.value;
        if (document.activeElement === input && keystrokes === start) input.select();
        return;
      }
      if (keystrokes === start && ++frames < 600) requestAnimationFrame(step);
    };
    step();
  };

  // --- what the server asks ----------------------------------------------------------------
  const tabId = (() => {
    try {
      let id = sessionStorage.getItem("scalejam.tab");
      if (!id) {
        id = Math.random().toString(36).slice(2) + Date.now().toString(36);
        sessionStorage.setItem("scalejam.tab", id);
      }
      return id;
    } catch (err) {
      return "";
    }
  })();
  let rendererInfo = null; // asked once: each question makes a WebGL context
  const renderer = () => rendererInfo || (rendererInfo = askRenderer());
  const askRenderer = () => {
    try {
      const gl = document.createElement("canvas").getContext("webgl");
      if (!gl) return { name: "none", software: true };
      const ext = gl.getExtension("WEBGL_debug_renderer_info");
      const name = String(gl.getParameter(ext ? ext.UNMASKED_RENDERER_WEBGL : gl.RENDERER));
      return { name, software: /swiftshader|llvmpipe|softpipe|software|basic render/i.test(name) };
    } catch (err) {
      return { name: "unknown", software: false };
    }
  };
  const copy = (text) => {
    const fallback = () => {
      const ta = document.createElement("textarea");
      ta.value = text;
      ta.style.position = "fixed";
      ta.style.opacity = "0";
      document.body.appendChild(ta);
      ta.select();
      let ok = false;
      try {
        ok = document.execCommand("copy");
      } catch (err) {
        ok = false;
      }
      ta.remove();
      return ok;
    };
    if (navigator.clipboard && window.isSecureContext) {
      navigator.clipboard.writeText(text).catch(fallback);
      return true;
    }
    return fallback();
  };
  // The tab's stored pins (app/startup.py STORAGE_PINS), sent with the report: one round trip
  // fewer before the first result. null: none stored.
  const storedPins = (kind) => { // "pins", or "armpins" (app/arm_view.py STORAGE_ARM_PINS)
    try {
      return localStorage.getItem(`${PREFIX}scalejam.${kind}.${tabId}`);
    } catch (err) {
      return null;
    }
  };
  // A result tab the server asked for (arm mode turned on: the "Arm" tab): viser's dock strip
  // names each tab by its container id (data-dock-tab) and activates it on Enter, as its
  // keyboard users do; the strip may not be drawn yet, so the ask waits for it.
  let wantedTab = "";
  const showWantedTab = () => {
    if (!wantedTab) return;
    const tab = document.querySelector(`[role=tab][data-dock-tab="${CSS.escape(wantedTab)}"]`);
    if (!tab) return;
    wantedTab = "";
    if (tab.getAttribute("aria-selected") !== "true") {
      tab.dispatchEvent(new KeyboardEvent("keydown", { key: "Enter", bubbles: true }));
    }
  };
  window.scalejam = {
    // The server reads this back with client.local_storage.get_item("scalejam.hello.<nonce>").
    hello(nonce) {
      const info = { query: location.search, origin: location.origin, tab: tabId,
                     renderer: renderer(), dark: matchMedia("(prefers-color-scheme: dark)").matches,
                     width: Math.round(window.innerWidth), pins: storedPins("pins"),
                     armPins: storedPins("armpins") };
      try {
        localStorage.setItem(`${PREFIX}scalejam.hello.${nonce}`, JSON.stringify(info));
      } catch (err) {
        // no storage: the server falls back to the defaults after its timeout
      }
    },
    setQuery(query) {
      const url = location.pathname + (query ? `?${query}` : "");
      if (url !== location.pathname + location.search) history.replaceState(null, "", url);
    },
    ids(map) { // the server's ids for the page's widgets: {boxes: {id: kind}, undo, redo, ...}
      ids.boxes = new Map(Object.entries(map.boxes || {}));
      for (const k of ["undo", "redo", "mapCell", "width", "held", "painted", "ready"]) {
        ids[k] = String(map[k] || "");
      }
      sentWidth = -1; // a new page of widgets: its layout follows the window from now on
      reportWidth();
      idsCame();
      enhance();
    },
    refused(uuid, text) { // a committed value was refused and the value in force is back
      selectRestored(String(uuid), String(text));
    },
    setTitle(title) {
      document.title = title;
    },
    showTab(id) { // bring a result tab to the front, by its container id (a tab handle's _id;
      // "": none asked for)
      wantedTab = String(id);
      showWantedTab();
    },
    lock(uuids) { // presenter mode: the controls another tab presents with ([]: none)
      locked = new Set((uuids || []).map(String));
      markLocked();
    },
    render(fast) { // the server's render detail: fast, or high quality (app/display.py)
      detailed = !fast;
      applyResolution();
    },
    get idleFrames() { return heldBack; }, // the idle 3D frames a held slider skipped (tests)
    link() { // the shareable link: never the /t/<token>/ part of this tab's address
      return location.origin + location.pathname.replace(/^\/t\/[^/]*\/?/, "/") +
        location.search;
    },
    copy,
  };

  // --- the 3D's resolution on a software renderer -------------------------------------------
  // A software rasteriser (SwiftShader, llvmpipe) spends most of a 3D frame filling pixels, on
  // the page's main thread, and the plots' paint waits for it. There the 3D is drawn at
  // SOFTWARE_RESOLUTION of the device's pixel ratio (0.36 of the pixels), through viser's own
  // fixed-DPR developer setting (the one its ?fixedDpr= parameter and its dev panel set),
  // unless the server's render detail is high quality. The frame times:
  // benchmarks/bench_app.py --against-bare.
  const SOFTWARE_RESOLUTION = 0.6;
  let detailed = false;
  function applyResolution() {
    const points = window.__viserTestpoints;
    const settings = points && points.devSettings;
    if (!settings || !renderer().software) return;
    settings.set({ fixedDpr: detailed ? null : window.devicePixelRatio * SOFTWARE_RESOLUTION });
  }
  applyResolution();

  // --- the window's width: the server re-fits the panels to it ------------------------------
  // Sent to the server's hidden "window width" number on every resize, at most once per
  // animation frame (the latest width wins; nothing waits on a clock).
  let sentWidth = -1;
  function reportWidth() {
    const w = Math.round(window.innerWidth);
    if (!ids.width || transport === null || w === sentWidth || w <= 0) return;
    sentWidth = w;
    post(ids.width, w);
  }
  let resizeQueued = false;
  window.addEventListener("resize", () => {
    if (resizeQueued) return;
    resizeQueued = true;
    requestAnimationFrame(() => {
      resizeQueued = false;
      reportWidth();
    });
  });

  // --- a held slider: on a software renderer the server holds the 3D back until it is let go -
  // (app/display.py): pressed on a slider's track or thumb, let go anywhere, or the window
  // loses focus. Reported to the server's hidden "slider held" number. The release waits
  // until the page has gone QUIET_FRAMES animation frames without a change to its document
  // (the plot of the drag's last value arrives a few frames after the pointer is let go, and
  // a software renderer's 3D frames, which the release brings for a quarter of a second,
  // would hold up its paint), and at most MAX_RELEASE_FRAMES frames (playback changes the
  // page all the time). Frames, never a clock: the wait keeps the page's own pace, and the
  // view the server sends on release is its latest result's, whenever the release comes. A
  // new press in between keeps the hold.
  // Calls done({frames, quiet}) once the document has gone ``quiet`` animation frames in a row
  // without a change, or after ``most`` frames, whichever comes first; never once cancelled()
  // is true. ``changed``: the first frame counts as changed (a batch just applied redraws in
  // it). Frames, never a clock.
  const whenStill = (quiet, most, cancelled, done, changed = false) => {
    let frames = 0;
    let still = 0;
    let dirty = changed;
    const watcher = new MutationObserver(() => { dirty = true; });
    watcher.observe(document.body, { subtree: true, childList: true, characterData: true,
                                     attributes: true });
    const frame = () => {
      if (cancelled()) {
        watcher.disconnect();
        return;
      }
      frames += 1;
      still = dirty ? 0 : still + 1;
      dirty = false;
      if (still < quiet && frames < most) {
        requestAnimationFrame(frame);
        return;
      }
      watcher.disconnect();
      done({ frames, quiet: still });
    };
    requestAnimationFrame(frame);
  };
  const QUIET_FRAMES = 4;
  const MAX_RELEASE_FRAMES = 30;
  let holding = false;
  let presses = 0;
  const sliderAt = (el) => { // the slider control (its root has the control's id) under el
    for (let a = el; a && a !== document.body; a = a.parentElement) {
      if (a.id && ids.boxes.has(a.id)) return a.querySelector("[role=slider]") ? a : null;
    }
    return null;
  };
  const reportHeld = (held) => {
    if (held === holding || !ids.held) return;
    holding = held;
    post(ids.held, held ? 1 : 0);
  };
  window.addEventListener("pointerdown", (e) => {
    if (e.button === 0 && sliderAt(e.target)) {
      presses += 1;
      reportHeld(true);
      if (renderer().software) idleFramesHeldBack();
    }
  }, true);
  const letGo = () => {
    if (!holding) return;
    const press = presses; // pressed again meanwhile (still held), or already let go: no wait
    whenStill(QUIET_FRAMES, MAX_RELEASE_FRAMES, () => press !== presses || !holding, (wait) => {
      window.scalejam.released = wait; // the last release's wait (tests read it)
      reportHeld(false);
    });
  };
  window.addEventListener("pointerup", letGo, true);
  window.addEventListener("pointercancel", letGo, true);
  window.addEventListener("blur", () => reportHeld(false), true); // (no frames may follow)

  // --- no idle 3D frames while a slider is held on a software renderer ----------------------
  // viser's client draws a frame every second even when nothing changed (its "heartbeat", a
  // safety net for a change that requests no frame: RENDER_HEARTBEAT_MS in its App.tsx). In
  // SwiftShader that frame holds the page 100-250 ms, and a drag's plots, its last value's
  // among them, waited behind it. While a slider is held the server sends the 3D nothing
  // (app/display.py), so there, on the software path, a frame of the scene is drawn only when
  // viser requested one (that frame and the REQUESTED_FRAMES after it: its requests have
  // tails), when the canvas's size or the camera changed since the last frame drawn, or when
  // it renders to a target (a capture). Everything else is drawn as before.
  const REQUESTED_FRAMES = 3;
  let requestedFrames = 0; // frames still to draw after viser's last request
  let drawnKey = ""; // the canvas size and camera of the last frame drawn
  const frameKey = (r, camera) => {
    if (camera.matrixWorldAutoUpdate !== false) camera.updateMatrixWorld(); // (render would)
    return `${r.domElement.width}x${r.domElement.height}|` +
      `${camera.matrixWorld.elements.join(",")}|${camera.projectionMatrix.elements.join(",")}`;
  };
  const heldBack = { skipped: 0 }; // tests read it (window.scalejam.idleFrames)
  function idleFramesHeldBack() { // hook viser's scene and renderer, once each
    const m = window.__viserMutable;
    if (!m || !m.scene || !m.requestRender) return;
    if (!m.requestRender.scalejam) { // (viser sets its own again when its viewer remounts)
      const ask = m.requestRender;
      m.requestRender = function (...a) {
        requestedFrames = REQUESTED_FRAMES + 1;
        return ask.apply(this, a);
      };
      m.requestRender.scalejam = true;
    }
    const scene = m.scene;
    if (scene.scalejamHooked) return;
    scene.scalejamHooked = true;
    const before = scene.onBeforeRender;
    scene.onBeforeRender = function (r, ...rest) { // three.js passes the renderer drawing it
      if (!r.scalejamDraw) {
        const draw = r.render;
        r.scalejamDraw = draw;
        r.render = function (target, camera) {
          const key = target === m.scene ? frameKey(this, camera) : "";
          if (key && holding && !detailed && requestedFrames === 0 && key === drawnKey &&
              this.getRenderTarget() === null && m.requestRender.scalejam) {
            heldBack.skipped += 1;
            return undefined;
          }
          if (key) {
            drawnKey = key;
            requestedFrames = Math.max(0, requestedFrames - 1);
          }
          return draw.call(this, target, camera);
        };
      }
      return before.call(this, r, ...rest);
    };
  }

  // --- a publish's plots painted: on a software renderer a new result's 3D waits for them ----
  // (app/display.py): its frame would otherwise run before their paint. The server numbers
  // each publish (k > 0) in a GUI-only batch after its plots; the page answers -k once its
  // document has been still for PAINT_QUIET_FRAMES animation frames after that number (the
  // plots redrawn and painted), or after MAX_PAINT_FRAMES frames (playback changes the page
  // all the time), or at once in a hidden tab (it paints nothing, and draws no frames). Frames,
  // never a clock. A newer number replaces one still waiting (the server answers only its
  // latest), and a number is answered once (in presenter mode every viewer's page answers).
  const PAINT_QUIET_FRAMES = 2;
  const MAX_PAINT_FRAMES = 30;
  let paintWanted = 0; // the number awaiting its answer (0: none)
  let paintAnswered = 0;
  let paintLoop = 0; // the wait in force (a newer number's, or the tab hidden, ends an older)
  const answerPainted = (wait) => {
    const k = paintWanted;
    paintWanted = 0;
    paintLoop += 1;
    if (k === 0 || k === paintAnswered) return;
    paintAnswered = k;
    window.scalejam.painted = k; // the last number answered, and its wait (tests read them)
    window.scalejam.paintWait = { ...wait, hidden: document.hidden };
    post(ids.painted, -k);
  };
  const askedPainted = (k) => {
    paintWanted = k;
    if (document.hidden) {
      answerPainted({ frames: 0, quiet: 0 });
      return;
    }
    const loop = ++paintLoop;
    whenStill(PAINT_QUIET_FRAMES, MAX_PAINT_FRAMES, () => loop !== paintLoop, answerPainted,
              true); // (the batch itself: its plots redraw after it)
  };
  document.addEventListener("visibilitychange", () => {
    if (document.hidden && paintWanted !== 0) answerPainted({ frames: 0, quiet: 0 });
  });
  // Numbers that came before the server's ids (their call runs inside a 3D frame, a batch
  // applied at once may overtake it): each control's last, until the ids come.
  let early = new Map();
  function incoming(event) { // every batch the server sends (viser's handler applies it)
    const d = event.data;
    if (!d || d.type !== "message_batch" || !Array.isArray(d.messages)) return;
    for (const m of d.messages) {
      if (!m || m.type !== "GuiUpdateMessage" || !m.updates ||
          typeof m.updates.value !== "number" || !(m.updates.value > 0)) continue;
      if (ids.painted) {
        if (m.uuid === ids.painted) askedPainted(m.updates.value);
      } else if (early !== null && (early.has(m.uuid) || early.size < 1000)) {
        early.set(m.uuid, m.updates.value);
      }
    }
  }
  const idsCame = () => { // a number that came before them is answered now
    const k = early !== null && ids.painted ? early.get(ids.painted) : undefined;
    early = null;
    if (k !== undefined) askedPainted(k);
  };

  // --- keyboard: undo / redo ---------------------------------------------------------------
  const clickButton = (uuid) => {
    const b = uuid ? document.getElementById(uuid) : null;
    if (b && b.tagName === "BUTTON" && !b.disabled) {
      b.click();
      return true;
    }
    return false;
  };
  document.addEventListener("keydown", (e) => {
    if (!(e.ctrlKey || e.metaKey) || boxOf(e.target)) return; // a box keeps its own undo
    const key = e.key.toLowerCase();
    if (key === "z" || key === "y") {
      const redo = key === "y" || e.shiftKey;
      if (clickButton(redo ? ids.redo : ids.undo)) e.preventDefault();
    }
  });

  // --- accessibility: folders by keyboard, labelled sliders, contrast ------------------------
  const style = document.createElement("style");
  style.textContent = [
    // Mantine's "dimmed" grey is 3.3:1 on white; this is 7.5:1 (WCAG AA needs 4.5:1).
    // (Mantine sets it on :root[data-mantine-color-scheme], hence the selector and !important)
    ":root,:root[data-mantine-color-scheme=light]{--mantine-color-dimmed:#495057!important}",
    ":root[data-mantine-color-scheme=dark]{--mantine-color-dimmed:#ced4da!important}",
    ".mantine-Slider-markLabel{font-size:11px!important}",
    "[data-scalejam-folder]:focus-visible{outline:2px solid #1c7ed6;outline-offset:1px}",
    // presenter mode: a control another tab presents with looks and acts disabled here (the
    // server refuses it anyway, and says so)
    "[data-scalejam-locked]{opacity:.45;pointer-events:none}",
    // viser's own "Software WebGL rendering detected" toast never closes and covers the
    // tabs; the explorer says the same once, in a notification that closes.
    "#webgl-software-rendering{display:none!important}",
    // viser's phone layout (one bottom sheet: the controls, then each panel as a section):
    // the results' section first, so the plot and the metrics show without scrolling past
    // every control (the server opens that section; its chevron closes it).
    "[data-scalejam-sheet]{display:flex;flex-direction:column}",
    "[data-scalejam-sheet]>[data-scalejam-first]{order:-1}",
    "[data-scalejam-sheet]>[data-scalejam-top]{order:-2}",
  ].join("\n");
  document.head.appendChild(style);
  document.body.appendChild(tip);
  const labelFor = (id) => {
    const lab = id ? document.querySelector(`label[for="${CSS.escape(id)}"]`) : null;
    return lab ? lab.textContent.trim() : "";
  };
  // --- presenter mode: the controls another tab holds ----------------------------------------
  // Each one's row (the control with its label[for], else the control alone) is marked, and
  // marked again when viser mounts it anew (a folder opened): enhance() runs on every mount.
  let locked = new Set();
  const rowOf = (el, uuid) => {
    const label = `label[for="${CSS.escape(uuid)}"]`;
    for (let a = el, i = 0; a && a !== document.body && i <= 6; a = a.parentElement, i++) {
      if (a.querySelector(label)) return a;
    }
    return el;
  };
  const markLocked = () => {
    for (const row of document.querySelectorAll("[data-scalejam-locked]")) {
      if (locked.has(row.dataset.scalejamLocked)) continue;
      delete row.dataset.scalejamLocked;
      row.removeAttribute("aria-disabled");
    }
    for (const uuid of locked) {
      const el = document.getElementById(uuid) || inputOf(uuid);
      if (!el) continue; // not mounted (a closed folder): marked when it is
      const row = rowOf(el, uuid);
      if (row.dataset.scalejamLocked === uuid) continue;
      row.dataset.scalejamLocked = uuid;
      row.setAttribute("aria-disabled", "true");
    }
  };
  // --- the first plot drawn: the collapsed folders' controls may mount (app/lazy.py) --------
  // Reported to the server's hidden "page ready" number once the first plot has its data and
  // two animation frames have passed (so the 3D's first frame is not held up either).
  let readySent = false;
  const reportReady = () => {
    if (readySent || !ids.ready || transport === null) return;
    const g = document.querySelector(".js-plotly-plot");
    if (!(g && g.data && g.data.length)) return;
    readySent = true;
    requestAnimationFrame(() => requestAnimationFrame(() => post(ids.ready, 1)));
  };
  const enhance = () => {
    if (locked.size) markLocked();
    reportReady();
    for (const [uuid, kind] of ids.boxes) { // sliders and their boxes: named for screen readers
      if (kind !== "number") continue;
      const name = labelFor(uuid);
      const root = document.getElementById(uuid);
      if (!name || !root) continue;
      const thumb = root.querySelector("[role=slider]");
      if (thumb && thumb.getAttribute("aria-label") !== name) thumb.setAttribute("aria-label", name);
      const box = inputOf(uuid);
      if (box && box.getAttribute("aria-label") !== name) box.setAttribute("aria-label", name);
    }
    // A folder's header is the clickable sibling before its collapsible body.
    // (viser's Folder: <Paper><Paper onClick=toggle>label</Paper><Collapse>...</Collapse>)
    for (const body of document.querySelectorAll("div[aria-hidden]")) {
      const head = body.previousElementSibling;
      if (!head || head.dataset.scalejamFolder || head.style.cursor !== "pointer") continue;
      head.dataset.scalejamFolder = "1";
      head.tabIndex = 0;
      head.setAttribute("role", "button");
      head.addEventListener("keydown", (e) => {
        if (e.key === "Enter" || e.key === " ") {
          e.preventDefault();
          head.click();
        }
      });
    }
    // A collapsed folder holds its controls in a hidden unlabelled folder (app/lazy.py), and
    // viser narrows the label column by one step per folder, unlabelled ones too
    // (LabeledInput: `7.25 - folderDepth * 0.6375` em), so those labels came out a step
    // narrower than the open folders'. Each label's column gets the width of the labelled
    // folders around it (a marked folder's header is the first child of its frame).
    for (const lab of document.querySelectorAll("label[for]:not([data-scalejam-depth])")) {
      const col = lab.parentElement && lab.parentElement.parentElement;
      if (!col || !col.style.width.endsWith("em")) continue;
      let depth = 0;
      for (let a = col.parentElement; a && a !== document.body; a = a.parentElement) {
        const head = a.firstElementChild;
        if (head && head.dataset.scalejamFolder) depth++;
      }
      lab.dataset.scalejamDepth = String(depth);
      const want = `${7.25 - depth * 0.6375}em`;
      if (col.style.width !== want) col.style.width = want;
    }
    // The design map (the explorer's one heatmap): a click on a cell fills in the map's "go to
    // cell" box and commits it (neither viser nor plotly tells the server about plot clicks).
    for (const gd of document.querySelectorAll(".js-plotly-plot")) {
      if (gd.dataset.scalejamMap || typeof gd.on !== "function") continue;
      if (!(gd.data || []).some((t) => t.type === "heatmap")) continue;
      gd.dataset.scalejamMap = "1";
      gd.on("plotly_click", (ev) => {
        const p = ev && ev.points && ev.points[0];
        if (!p || p.data.type !== "heatmap") return;
        goToCell(`${p.x}, ${p.y}`);
      });
    }
    sheetFirst();
    aboveSheet();
    showWantedTab();
    for (const el of document.querySelectorAll("[role=alert] div, [role=alert] p")) {
      // viser's upload button says "success" before the server has read the file.
      if (el.childElementCount === 0 && el.textContent === "File uploaded successfully.") {
        el.textContent = "Received; checking it...";
      }
    }
    release();
  };
  // The phone layout's panel sections (viser's MobilePanelSection: a Tabs root whose header
  // names the panel, "Expand panel ..."/"Collapse panel ...") come after the controls in the
  // sheet's body (the element that starts with the divider under the sheet's handle); the
  // one holding the results' section is ordered first, under that divider.
  const phone = matchMedia("(max-width: 36em)"); // viser's breakpoint for its bottom sheet
  const sheetFirst = () => {
    if (!phone.matches) return;
    const head = document.querySelector(
      "[aria-label^='Expand panel'], [aria-label^='Collapse panel']");
    let item = head && head.closest(".mantine-Tabs-root");
    for (let i = 0; i < 4 && item && item.parentElement; i++) {
      const body = item.parentElement;
      const divider = body.firstElementChild;
      if (divider && divider !== item && divider.classList.contains("mantine-Divider-root")) {
        if (item.dataset.scalejamFirst) return;
        body.dataset.scalejamSheet = "1";
        divider.dataset.scalejamTop = "1";
        item.dataset.scalejamFirst = "1";
        return;
      }
      item = body;
    }
  };
  // On the phone layout the sheet covers the 3D's lower part (at 390x844 from y = 338 down,
  // and the unjammed assembly was behind it): the picture's middle is moved up to the middle
  // of the canvas above the sheet, through the camera's view offset (three.js: the picture is
  // drawn as the lower part of a taller one), so the framing, the orbit and the picking all
  // keep to it. Measured again whenever the page changes or resizes (the sheet folded away
  // gives the whole canvas back).
  let sheetBox = null; // the sheet's fixed-position frame (viser's Paper)
  let sheetSized = null; // its size followed (folded, unfolded): one observer, of the latest
  const sheetTop = () => {
    if (!sheetBox || !sheetBox.isConnected) {
      sheetBox = null;
      for (let a = document.querySelector("[data-scalejam-sheet]"); a && a !== document.body;
        a = a.parentElement) {
        if (getComputedStyle(a).position === "fixed") {
          sheetBox = a;
          if (sheetSized === null) {
            sheetSized = new ResizeObserver(() => requestAnimationFrame(aboveSheet));
          }
          sheetSized.disconnect();
          sheetSized.observe(a);
          break;
        }
      }
    }
    return sheetBox ? sheetBox.getBoundingClientRect().top : null;
  };
  let bandShift = 0; // [CSS px] the picture moved up by
  const aboveSheet = () => {
    const m = window.__viserMutable;
    const cam = m && m.camera;
    const canvas = m && m.canvas;
    if (!cam || !canvas || typeof cam.setViewOffset !== "function") return;
    const r = canvas.getBoundingClientRect();
    const top = phone.matches ? sheetTop() : null;
    const shift = top !== null && top > r.top && top < r.bottom ? Math.round((r.bottom - top) / 2)
      : 0;
    if (shift === bandShift && (shift === 0 || (cam.view && cam.view.fullHeight === r.height &&
                                                cam.view.fullWidth === r.width))) return;
    bandShift = shift;
    if (shift === 0) cam.clearViewOffset();
    else cam.setViewOffset(r.width, r.height, 0, shift, r.width, r.height);
    if (m.requestRender) m.requestRender();
  };
  window.addEventListener("resize", () => requestAnimationFrame(aboveSheet));
  const goToCell = (text) => {
    const input = ids.mapCell ? inputOf(ids.mapCell) : null;
    if (input) show(input, text); // not focused: sent at once
  };
  let queued = false;
  new MutationObserver(() => {
    if (queued) return;
    queued = true;
    requestAnimationFrame(() => {
      queued = false;
      enhance();
    });
  }).observe(document.body, { childList: true, subtree: true, attributes: true,
                              attributeFilter: ["aria-valuemin", "aria-valuemax"] });
  enhance();
})();
