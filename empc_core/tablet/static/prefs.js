// The person's own display: text size (100, 150 or 200 %), high contrast, and reading each new
// question aloud. Kept in this browser's localStorage under a key made from the tablet's
// token, which the study keeps per participant, so the same person finds their settings again
// after a reload or a restart; until they choose, the run's tablet options decide.
(function () {
  "use strict";
  const SIZES = [100, 150, 200];

  function keyFor(token) {
    // FNV-1a of the token: the key names the participant without spelling out their token
    let h = 0x811c9dc5;
    for (let i = 0; i < token.length; i++) { h ^= token.charCodeAt(i); h = Math.imul(h, 0x01000193) >>> 0; }
    return "empc-tablet-display-" + h.toString(16);
  }

  function create(token) {
    const key = keyFor(token);
    let stored = {};
    try { stored = JSON.parse(localStorage.getItem(key) || "{}") || {}; } catch (e) { stored = {}; }
    const prefs = { textSize: 100, highContrast: false, readAloud: false };
    let chosen = Object.keys(stored).length > 0;  // the person chose on this device: the run's defaults no longer apply
    Object.assign(prefs, pick(stored));

    function pick(source) {
      const out = {};
      if (SIZES.includes(source.textSize)) out.textSize = source.textSize;
      if (typeof source.highContrast === "boolean") out.highContrast = source.highContrast;
      if (typeof source.readAloud === "boolean") out.readAloud = source.readAloud;
      return out;
    }
    function apply() {
      const root = document.documentElement;
      root.dataset.textSize = String(prefs.textSize);
      root.dataset.contrast = prefs.highContrast ? "high" : "normal";
    }
    function defaults(display) {
      // the run's tablet options: the display until the person chooses their own
      if (chosen || !display) return;
      Object.assign(prefs, pick({ textSize: display.text_size, highContrast: display.high_contrast,
                                  readAloud: display.read_aloud }));
      apply();
    }
    function set(name, value) {
      prefs[name] = value;
      chosen = true;
      try { localStorage.setItem(key, JSON.stringify(prefs)); } catch (e) { /* private mode: this visit only */ }
      apply();
    }

    // -- reading aloud: the browser's speech synthesis, where it has a voice
    const synth = "speechSynthesis" in window ? window.speechSynthesis : null;
    function hasVoice() { return !!synth && synth.getVoices().length > 0; }
    function speak(text) {
      if (!prefs.readAloud || !hasVoice() || !text) return false;
      synth.cancel();  // a new question replaces what was being read
      const utterance = new SpeechSynthesisUtterance(text);
      utterance.rate = 0.9;
      synth.speak(utterance);
      return true;
    }
    function onVoices(callback) { if (synth) synth.addEventListener("voiceschanged", callback); }

    apply();
    return { prefs, set, defaults, hasVoice, speak, onVoices, SIZES };
  }

  window.TabletPrefs = { create, keyFor };
})();
