// scalejam explorer: what the page does that viser's client does not.
//
// Sent once per tab by app/page.py through viser's RunJavascriptMessage (the channel viser
// itself uses for plotly.js), so it runs on the explorer's own origin under its CSP. It:
//   * commits typed values on Enter, blur or a pause, never keystroke by keystroke (viser's
//     boxes send every keystroke, and a server reply would rewrite the box under the cursor);
//   * reports the tab's link query, its WebGL renderer and a per-tab id to the server;
//   * keeps the address bar's query equal to the scenario, so a reload restores it;
//   * names the tab, copies links, gives Ctrl+Z / Ctrl+Shift+Z to Undo / Redo;
//   * makes folders reachable by Tab, labels sliders for screen readers, raises contrast.
// Everything is idempotent: a second copy of this script does nothing.
(() => {
  if (window.scalejam) return;
  const HOLD_MS = 700; // a pause this long after the last keystroke commits the value
  const PREFIX = "viser-user:"; // viser's localStorage namespace (client.local_storage)

  // --- typed values: hold, then commit --------------------------------------------------------
  const boxOf = (el) =>
    el && el.tagName === "INPUT" &&
    el.closest(".mantine-NumberInput-root, .mantine-TextInput-root");
  const numberBoxOf = (el) =>
    el && el.tagName === "INPUT" && el.closest(".mantine-NumberInput-root");
  const held = new Map(); // uuid -> [worker, data]
  let timer = null;
  // Enter commits; viser sends a box's value through a 50 ms throttle, so the value typed just
  // before Enter may reach us after it. Until the next keystroke, such a value goes through.
  let committed = false;
  const send = Worker.prototype.postMessage;
  const flush = () => {
    if (timer !== null) {
      clearTimeout(timer);
      timer = null;
    }
    for (const [worker, data] of held.values()) send.call(worker, data);
    held.clear();
  };
  Worker.prototype.postMessage = function (data, transfer) {
    const m = data && data.type === "send" ? data.message : null;
    if (m && m.type === "GuiUpdateMessage" && boxOf(document.activeElement) && !committed) {
      held.set(m.uuid, [this, data]); // the newest value per control wins
      if (timer !== null) clearTimeout(timer);
      timer = setTimeout(flush, HOLD_MS);
      return undefined;
    }
    return transfer === undefined ? send.call(this, data) : send.call(this, data, transfer);
  };
  const setNative = Object.getOwnPropertyDescriptor(HTMLInputElement.prototype, "value").set;
  const tip = document.createElement("div");
  tip.setAttribute("role", "status");
  tip.style.cssText =
    "position:fixed;z-index:10000;display:none;max-width:16rem;padding:4px 8px;" +
    "font:12px sans-serif;background:#212529;color:#fff;border-radius:4px;pointer-events:none";
  const showTip = (el, text) => {
    const r = el.getBoundingClientRect();
    tip.textContent = text;
    tip.style.left = `${Math.max(4, r.left - 120)}px`;
    tip.style.top = `${r.bottom + 4}px`;
    tip.style.display = "block";
    clearTimeout(showTip.t);
    showTip.t = setTimeout(() => (tip.style.display = "none"), 2500);
  };
  document.addEventListener("focusin", (e) => {
    if (numberBoxOf(e.target)) e.target.dataset.scalejamBefore = e.target.value;
    if (boxOf(e.target)) committed = false;
  }, true);
  document.addEventListener("keydown", (e) => {
    if (!boxOf(e.target)) return;
    if (e.key === "Enter") {
      flush();
      committed = true;
    } else if (e.key.length === 1 || e.key === "Backspace" || e.key === "Delete") {
      committed = false; // typing again: hold until the next commit
    }
    if (numberBoxOf(e.target)) exponent(e);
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
      if (Number.isFinite(v)) {
        setNative.call(box, decimal(v));
        box.dispatchEvent(new Event("input", { bubbles: true }));
        committed = true;
        flush();
      }
      tip.style.display = "none";
      return;
    } else {
      return;
    }
    e.preventDefault();
    if (expo) showTip(box, expoText());
    else tip.style.display = "none";
  }
  document.addEventListener("focusout", (e) => {
    const box = numberBoxOf(e.target);
    if (expo && expo.box === e.target) expo = null;
    if (box && e.target.value.trim() === "" && e.target.dataset.scalejamBefore) {
      // An emptied box sends nothing; show the value that is still in force.
      setNative.call(e.target, e.target.dataset.scalejamBefore);
      e.target.dispatchEvent(new Event("input", { bubbles: true }));
      showTip(e.target, "Empty: the previous value is kept.");
    }
    if (boxOf(e.target)) flush();
    // On blur the box clamps a typed value to the slider's ends and sends the clamped value;
    // the server decides about ranges (it widens the slider, or refuses and says why). So a
    // value beyond the ends keeps its blur from the box until the slider has room for it,
    // or the server has put the value in force back.
    if (box && outOfRange(e.target)) {
      e.stopPropagation();
      releaseWhenInRange(e.target);
    }
  }, true);
  const rangeOf = (input) => {
    const row = input.closest(".mantine-Flex-root");
    const thumb = row && row.querySelector("[role=slider]");
    if (!thumb) return null;
    return [Number(thumb.getAttribute("aria-valuemin")),
            Number(thumb.getAttribute("aria-valuemax"))];
  };
  const outOfRange = (input) => {
    const r = rangeOf(input);
    const v = Number(input.value);
    return r !== null && Number.isFinite(v) && (v < r[0] || v > r[1]);
  };
  const releaseWhenInRange = (input) => {
    let tries = 0;
    const t = setInterval(() => {
      if (outOfRange(input) && ++tries < 100) return;
      clearInterval(t);
      if (document.activeElement !== input) {
        input.dispatchEvent(new FocusEvent("focusout", { bubbles: true }));
      }
    }, 100);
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
  const renderer = () => {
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
  window.scalejam = {
    // The server reads this back with client.local_storage.get_item("scalejam.hello.<nonce>").
    hello(nonce) {
      const info = { query: location.search, origin: location.origin, tab: tabId,
                     renderer: renderer(), dark: matchMedia("(prefers-color-scheme: dark)").matches };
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
    setTitle(title) {
      document.title = title;
    },
    link() { // the shareable link: never the /t/<token>/ part of this tab's address
      return location.origin + location.pathname.replace(/^\/t\/[^/]*\/?/, "/") +
        location.search;
    },
    copy,
  };

  // --- keyboard: undo / redo ---------------------------------------------------------------
  const clickButton = (text) => {
    for (const b of document.querySelectorAll("button")) {
      if (b.textContent.trim() === text && !b.disabled) {
        b.click();
        return true;
      }
    }
    return false;
  };
  document.addEventListener("keydown", (e) => {
    if (!(e.ctrlKey || e.metaKey) || boxOf(e.target)) return; // a box keeps its own undo
    const key = e.key.toLowerCase();
    if (key === "z" || key === "y") {
      const redo = key === "y" || e.shiftKey;
      if (clickButton(redo ? "Redo" : "Undo")) e.preventDefault();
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
  ].join("\n");
  document.head.appendChild(style);
  document.body.appendChild(tip);
  const labelFor = (id) => {
    const lab = id ? document.querySelector(`label[for="${CSS.escape(id)}"]`) : null;
    return lab ? lab.textContent.trim() : "";
  };
  const enhance = () => {
    for (const root of document.querySelectorAll(".mantine-Slider-root[id]")) {
      const name = labelFor(root.id);
      if (!name) continue;
      const thumb = root.querySelector("[role=slider]");
      if (thumb && thumb.getAttribute("aria-label") !== name) thumb.setAttribute("aria-label", name);
      const box = root.parentElement && root.parentElement.querySelector("input");
      if (box && box.getAttribute("aria-label") !== name) box.setAttribute("aria-label", name);
    }
    // A folder's header is the clickable first child of a folder's outer Paper.
    // (viser's Folder: <Paper><Paper onClick=toggle>label</Paper><Collapse>...</Collapse>)
    for (const head of document.querySelectorAll(
        ".mantine-Paper-root > .mantine-Paper-root:first-child")) {
      if (head.dataset.scalejamFolder || !head.nextElementSibling) continue;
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
    // The design map: a click on a cell fills in the "go to map cell" box and commits it
    // (neither viser nor plotly tells the server about plot clicks).
    for (const gd of document.querySelectorAll(".js-plotly-plot")) {
      const title = gd.layout && gd.layout.title && gd.layout.title.text;
      if (gd.dataset.scalejamMap || !title || !String(title).startsWith("Design map")) continue;
      if (typeof gd.on !== "function") continue;
      gd.dataset.scalejamMap = "1";
      gd.on("plotly_click", (ev) => {
        const p = ev && ev.points && ev.points[0];
        if (!p || p.data.type !== "heatmap") return;
        goToCell(`${p.x}, ${p.y}`);
      });
    }
    for (const el of document.querySelectorAll(".mantine-Notification-description")) {
      // viser's upload button says "success" before the server has read the file.
      if (el.textContent === "File uploaded successfully.") el.textContent = "Received; checking it...";
    }
  };
  const goToCell = (text) => {
    const lab = [...document.querySelectorAll("label")].find(
      (l) => l.textContent.trim() === "go to map cell (x, y)");
    let a = lab;
    let input = null;
    for (let i = 0; i < 6 && a && !input; i++) {
      a = a.parentElement;
      input = a && a.querySelector("input");
    }
    if (!input) return;
    setNative.call(input, text);
    input.dispatchEvent(new Event("input", { bubbles: true })); // not focused: sent at once
  };
  let queued = false;
  new MutationObserver(() => {
    if (queued) return;
    queued = true;
    requestAnimationFrame(() => {
      queued = false;
      enhance();
    });
  }).observe(document.body, { childList: true, subtree: true });
  enhance();
})();
