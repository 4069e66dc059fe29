// Switch scanning: the page highlights one control at a time (it takes the focus, so the focus
// ring shows it and a screen reader reads it) and a switch chooses it. Stop is the first
// control of every cycle; after the last control the highlight goes back to Stop.
//
//   one_switch: the highlight moves by itself every `interval_s`; any switch chooses.
//   two_switch: a `move` key moves the highlight to the next control, a `select` key chooses.
//
// A switch interface presents itself as key presses (Space / Enter, 1 / 2 by default). The
// scan state is announced through a live region ("Scanning: Green, 3 of 7").
(function () {
  "use strict";
  const norm = (key) => (key.length === 1 ? key.toLowerCase() : key);

  function name(el) {
    const text = el.getAttribute("aria-label") || el.textContent || el.getAttribute("title") || "";
    return text.trim().replace(/\s+/g, " ");
  }

  function create(o) {
    // o: {mode, interval_s, move: [keys], select: [keys], items: () => [elements], announce: (text) => void}
    const on = o.mode === "one_switch" || o.mode === "two_switch";
    const moveKeys = new Set((o.move || []).map(norm));
    const selectKeys = new Set((o.select || []).map(norm));
    let current = null;
    let timer = null;

    function highlight(el) {
      if (current && current !== el) current.classList.remove("scan-on");
      current = el;
      if (!el) return;
      el.classList.add("scan-on");
      el.focus({ preventScroll: true });
      el.scrollIntoView({ block: "nearest" });  // scroll-padding keeps it above the Stop bar
      const list = o.items();
      o.announce(`Scanning: ${name(el)}, ${list.indexOf(el) + 1} of ${list.length}.`);
    }
    function next() {
      const list = o.items();
      if (!list.length) { highlight(null); return; }
      const at = current ? list.indexOf(current) : -1;  // gone from the screen: start again at Stop
      highlight(list[(at + 1) % list.length]);
    }
    function tick() {
      clearInterval(timer);
      if (o.mode === "one_switch") timer = setInterval(next, o.interval_s * 1000);
    }
    function restart() {
      // a new screen: the cycle starts again at its first control, Stop
      if (!on) return;
      if (current) current.classList.remove("scan-on");
      current = null;
      next();
      tick();
    }
    function choose() {
      if (!current || !document.contains(current) || current.offsetParent === null) { restart(); return; }
      const chosen = current;
      chosen.click();
      // the highlight stays on what was chosen (unless the screen changed); it moves on from there
      if (o.mode === "one_switch") tick();
    }
    function handleKey(event) {
      // true when the key was a switch's (and is spent here, so a Space never also clicks)
      if (!on) return false;
      const key = norm(event.key);
      const moves = moveKeys.has(key), selects = selectKeys.has(key);
      if (!moves && !selects) return false;
      event.preventDefault();
      event.stopPropagation();
      if (event.type !== "keydown" || event.repeat) return true;  // a switch held down counts once
      if (o.mode === "one_switch" || selects) choose();
      else next();
      return true;
    }
    function follow(el) {
      // the focus moved otherwise (Tab, a new screen's first control): the scan goes on from there
      if (!on || el === current) return;
      if (o.items().includes(el)) {
        if (current) current.classList.remove("scan-on");
        current = el;
        el.classList.add("scan-on");
      }
    }
    function describe() {
      if (!on) return "";
      const keys = (list) => list.map((k) => (k === " " ? "Space" : k)).join(" or ");
      return o.mode === "one_switch"
        ? `Switch scanning is on: the highlight moves every ${o.interval_s} seconds; press your switch to choose. Stop comes first.`
        : `Switch scanning is on: ${keys(o.move)} moves the highlight, ${keys(o.select)} chooses. Stop comes first.`;
    }
    return { on, restart, handleKey, follow, describe, current: () => current };
  }

  window.TabletScan = { create };
})();
