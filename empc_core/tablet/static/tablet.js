// The participant's tablet. The server pushes the whole view over a WebSocket whenever it
// changes; this page draws it and sends back answers (naming the question's number), Stop,
// Continue, "More time" and the chosen engagement. Every answer input locks for `lock_ms`
// after a new question appears (counted from the moment the finger lifts, when one was down)
// and after it has been sent once, so a tap meant for something else never answers this question.
//
// Liveness: the page pings every `heartbeat_s`; when it hears nothing for `link_timeout_s`
// the link is lost: the page says so, shows no Stop that looks active, and reconnects with
// backoff (the server, hearing nothing, holds the robot). A reconnection re-syncs the whole
// view; a server that restarted (another `instance`) starts the page afresh. A page that is
// hidden (the screen locked, another app in front) cannot offer Stop: it closes its connection
// at once (the robot is held) and connects again the moment it is shown.
//
// Coming back: what the person has drawn on the open question is kept on this device
// (localStorage, by the server's instance and the question's number), so a reload, a locked
// screen or a dropped link brings the same question back with their drawing. While the robot
// waits after such a drop, the question says so in one line; the person answers, then presses
// "Go on" (the server lets the robot move only then). An answer is kept until its ack comes: one
// sent into a link that had just gone is sent again after the reconnection, with the same key,
// if its question is still open (the server takes an answer once, whatever the copies).
//
// Access: every screen works with Tab / Shift-Tab / Enter / Space and the arrow keys; the
// focus goes to each new screen's first control and never drops to the page; Escape stops the
// robot from anywhere. Switch scanning (scan.js) and the person's display (prefs.js) ride on
// the same controls. A control that is locked for a moment is aria-disabled, not disabled, so
// it keeps the focus.
(function () {
  "use strict";
  const token = new URLSearchParams(location.search).get("t") || "";
  const $ = (id) => document.getElementById(id);
  const el = (tag, props, text) => {
    const node = document.createElement(tag);
    Object.assign(node, props || {});
    if (text !== undefined) node.textContent = text;
    return node;
  };
  const CONTINUE_LOCK_MS = 1000;
  const ANGLE_STEP = Math.PI / 12;  // 15 degrees per press of Turn
  const CURSOR_STEP = 0.04;         // an arrow key moves the drawing cursor by this share of the picture
  const CURSOR_FINE = 0.01;         // ... with Shift held
  const prefs = window.TabletPrefs.create(token);

  let socket = null;
  let connection = null;
  let instance = null;       // the server's instance: another one after a restart
  let heartbeatMs = 500;
  let linkTimeoutMs = 1500;
  let lastHeard = 0;         // Date.now() of the last message from the server
  let linkUp = false;        // a live, answered connection
  let everConnected = false;
  let pingTimer = null;
  let openTimer = null;
  let involveOpen = false;   // the involvement screen
  let pendingLevel = null;   // the level chosen there, not yet confirmed
  let involveOver = null;    // the question it was opened over, if any
  let settingsOpen = false;  // the display settings screen
  let settingsOver = "";     // the screen it was opened over (phaseKey): it closes when that changes
  const pointers = new Set(); // pointers down now
  let liftWait = false;      // a new question appeared under a finger: lock again from its lift
  let view = null;
  let shown = null;          // number of the question on screen
  let lockedUntil = 0;
  let sent = null;           // number of the question whose answer was sent
  let pending = null;        // that answer until its ack comes: {number, message}, the message with its key
  let resend = false;        // a reconnection: the first view says whether to send `pending` again
  let answers = 0;           // answers sent by this page (a part of each one's key)
  let marks = [];            // placed points [x, y] in image pixels
  let markSpots = [];        // for each mark, the index of the numbered spot it came from, or null
  let angle = null;
  let cursor = null;         // the keyboard's cursor on the picture [x, y] image px, or null
  let countdownTimer = null;
  let lockTimer = null;
  let retryMs = 250;
  const RETRY_MAX_MS = 2000;
  let stoppedShownAt = "";   // the stop (who | why) whose screen is shown
  let continueUntil = 0;     // Continue / Start take no press before this (Date.now())
  let told = null;           // number of the question whose outcome the notice tells
  let formValue = null;      // the form item's selected answer, sent by "Save and go on"
  let noticeTimer = null;
  let warned = null;         // "number|more_time" of the countdown whose warning was given
  let lastInput = "pointer"; // "key" once the person uses keys: a new text box then takes the focus
  let screenKey = "";        // which screen is up (a change restarts the scan)
  let scan = window.TabletScan.create({ mode: "off" });
  let scanConfig = "";
  let asleep = false;        // the page is hidden: no connection until it is shown again
  const DRAFT = "empc-draft:"; // localStorage key prefix of a question's drawing

  // -- the connection ----------------------------------------------------------------------
  function connect() {
    const scheme = location.protocol === "https:" ? "wss" : "ws";
    const ws = new WebSocket(`${scheme}://${location.host}/ws?t=${encodeURIComponent(token)}`);
    socket = ws;
    clearTimeout(openTimer);
    // a connection that does not open in time (the link is dead) is given up and tried again
    openTimer = setTimeout(() => { if (socket === ws && ws.readyState !== WebSocket.OPEN) drop(ws); }, linkTimeoutMs);
    ws.onopen = () => { clearTimeout(openTimer); lastHeard = Date.now(); };
    ws.onmessage = (event) => { if (socket === ws) { lastHeard = Date.now(); handle(JSON.parse(event.data)); } };
    ws.onclose = () => { if (socket === ws) drop(ws); };
  }
  let retryTimer = null;
  function drop(ws) {
    // the link is gone (closed, or silent for too long): forget this socket and try again
    ws.onopen = ws.onmessage = ws.onclose = null;
    try { ws.close(); } catch (e) { /* already closing */ }
    if (socket === ws) socket = null;
    linkDown();
    clearTimeout(retryTimer);
    if (asleep) return;  // shown again: connected at once
    retryTimer = setTimeout(connect, retryMs);
    retryMs = Math.min(retryMs * 2, RETRY_MAX_MS);
  }
  function visibility() {
    // hidden: nobody can press Stop here, so the robot must not count on it; shown: back at once
    if (document.hidden) {
      asleep = true;
      if (socket) drop(socket);
    } else if (asleep) {
      asleep = false;
      clearTimeout(retryTimer);
      retryMs = 250;
      if (!socket) connect();
    }
  }
  function heartbeat() {
    if (socket && socket.readyState === WebSocket.OPEN) socket.send('{"type":"ping"}');
  }
  function checkLink() {
    // every 100 ms: a link silent for link_timeout_s is lost, though it never closed
    if (linkUp && socket && Date.now() - lastHeard > linkTimeoutMs) drop(socket);
  }
  function finished() { return !!view && view.phase === "done"; }
  function send(message) {
    if (linkUp && socket && socket.readyState === WebSocket.OPEN) { socket.send(JSON.stringify(message)); return true; }
    if (!finished()) setNotice("Not connected: call the experimenter.", true);
    return false;
  }
  function handle(message) {
    if (message.type === "hello") {
      connection = message.connection;
      heartbeatMs = Math.round((message.heartbeat_s || 0.5) * 1000);
      linkTimeoutMs = Math.round((message.link_timeout_s || 2) * 1000);
      if (instance !== null && message.instance !== instance) restart();
      instance = message.instance;
      clearInterval(pingTimer);
      pingTimer = setInterval(heartbeat, heartbeatMs);
      retryMs = 250;
      linkUp = true;
      everConnected = true;
      // an answer sent just before the link went may never have arrived (no ack came): the
      // first view says whether its question is still open, and then it is sent again (once,
      // with the same key: the server takes an answer once whatever the times it arrives)
      resend = pending !== null;
      if (!resend) { sent = null; updateLock(); }
      return;
    }
    if (message.type === "view") { render(message); if (resend) sendAgain(); return; }
    if (message.type === "ack") { acknowledged(message); }
  }
  function restart() {
    // another server (the study command restarted): nothing on screen belongs to it
    shown = null; sent = null; told = null; view = null; formValue = null; pendingLevel = null;
    pending = null; resend = false;
    $("q-controls").replaceChildren();
    $("q-spots").replaceChildren();
    $("f-controls").replaceChildren();
  }
  let cameBack = false;
  let backTold = "";         // the "connection dropped" line told over the open question      // the link went since the question was drawn: it locks again when back
  function linkDown() {
    const wasUp = linkUp;
    linkUp = false;
    cameBack = true;
    clearInterval(pingTimer);
    if (finished()) {  // finished: nothing to stop, nothing to worry about
      setStatus(view.status.text);
      return;
    }
    if (!everConnected) { setStatus("Connecting to the robot…"); return; }
    setStatus("Not connected");
    for (const id of ["waiting", "question", "form", "stopped", "done", "involve", "settings"]) show(id, false);
    involveOpen = settingsOpen = false;
    show("involve-open", false);
    show("settings-open", false);
    show("lost", true);
    $("lost-more").textContent = view && view.watchdog
      ? "The robot has been held: it stops by itself when this tablet loses its connection. This tablet is trying to reconnect."
      : "Stop cannot reach the robot from this tablet. If the robot must stop, call the experimenter now. This tablet is trying to reconnect.";
    const stop = $("stop");
    stop.disabled = true;
    stop.classList.add("offline");
    stop.textContent = "Not connected: call the experimenter";
    stop.setAttribute("aria-label", "Stop cannot reach the robot: not connected. Call the experimenter.");
    setNotice("", false);
    stopCountdown();
    settle("lost");
    if (wasUp) announce("Connection lost. " + $("lost-more").textContent);
  }

  // -- small helpers -----------------------------------------------------------------------
  function setStatus(text) { $("status").textContent = text; }
  function setNotice(text, warn) {
    const notice = $("notice");
    clearTimeout(noticeTimer);
    notice.textContent = text;
    notice.classList.toggle("warn", !!warn);
  }
  function announce(text) { $("announce").textContent = text; }
  function show(id, visible) { $(id).hidden = !visible; }
  function capital(text) { return text ? text.charAt(0).toUpperCase() + text.slice(1) : text; }
  function plain(text) { return String(text).replace(/[_-]+/g, " "); }
  function seen(node) { return !!node && node.isConnected && node.getClientRects().length > 0 && !node.closest("[hidden]"); }
  function setOff(button, off, why) {
    // off: not usable now (aria-disabled keeps it focusable); why "wait" (a moment) or "none" (nothing to do yet)
    if (off) button.setAttribute("aria-disabled", "true"); else button.removeAttribute("aria-disabled");
    if (off && why === "none") button.dataset.unavailable = "1"; else delete button.dataset.unavailable;
  }
  function isOff(button) { return button.getAttribute("aria-disabled") === "true"; }
  let lockMs = 0;
  function locked() { return liftWait || Date.now() < lockedUntil || sent === shown; }

  // -- drawing the view --------------------------------------------------------------------
  function render(next) {
    const before = view;
    view = next;
    setupScan(view.access);
    prefs.defaults(view.access && view.access.display);
    $("stop").classList.remove("offline");
    show("lost", false);
    setStatus(view.status.text);
    // the involvement and display screens give way to anything the robot needs now: a new
    // question, a Stop, a form, the end (opened over the open question, they go back to it)
    const open = view.phase === "question" ? view.question.number : null;
    if (involveOpen && (!(view.phase === "status" || view.phase === "question") || (open !== null && open !== involveOver)
                        || !view.engagement.enabled)) closeInvolve();
    if (settingsOpen && phaseKey() !== settingsOver) closeSettings();
    const aside = involveOpen || settingsOpen;
    show("waiting", view.phase === "status" && !aside);
    show("question", view.phase === "question" && !aside);
    show("form", view.phase === "form" && !settingsOpen);
    show("stopped", view.phase === "stopped" && !settingsOpen);
    show("done", view.phase === "done" && !settingsOpen);
    show("involve", involveOpen);
    show("settings", settingsOpen);
    $("waiting-title").textContent = view.status.text;
    if (view.phase === "done") { $("done-title").textContent = view.status.text; if (before && before.phase !== "done") setNotice("", false); }
    $("waiting-more").textContent = view.phase === "status" ? "The robot will ask you when it needs you." : "";
    renderPlan();
    renderStop();
    renderInvolve();
    renderOpeners();
    tellLast(before);
    let fresh = false;
    if (view.phase === "form") { if (view.form.number !== shown) { buildForm(view.form); fresh = true; } }
    else if (view.phase === "question") fresh = renderQuestion(view.question);
    else if (view.phase !== "stopped") stopCountdown();
    if (view.phase !== "question") cameBack = false;
    settle(currentScreen(), fresh);
  }

  // what the robot said (an explanation) and what comes next, as the plan now stands
  function renderPlan() {
    const said = view.said || "";
    $("waiting-said").textContent = said;
    show("waiting-said", view.phase === "status" && said !== "");
    const plan = view.plan || {};
    const next = plan.next ? `Next: the ${plan.next}` + (plan.revised ? ` (${plan.revised})` : "") : "";
    $("plan-next").textContent = next;
    show("plan-next", view.phase === "status" && next !== "");
  }

  function renderStop() {
    const stop = $("stop");
    const stopped = view.phase === "stopped";
    // before Start the bar says the run has not started (the Start screen says what it will do)
    // after a drop the bar says the robot waits for the person (nobody stopped it)
    const waits = stopped && view.continue_label === "Go on";
    stop.textContent = view.phase === "done" ? "Finished"
      : stopped ? (view.start ? "Not started" : waits ? "Waiting" : "Stopped") : "Stop";
    stop.disabled = stopped || !view.can_stop;
    stop.setAttribute("aria-label", stopped ? (view.start ? "Not started: nothing moves yet. After Start, this button stops the robot"
      : waits ? "The robot is waiting for you" : "The robot is stopped")
      : view.phase === "done" ? "The robot has finished" : "Stop the robot");
    const key = stopped ? `${view.stopped_by}|${view.stop_reason}|${view.stop_text}` : "";
    if (stopped && stoppedShownAt !== key) {
      stoppedShownAt = key;
      const go = $("continue");
      continueUntil = Date.now() + CONTINUE_LOCK_MS;
      setOff(go, true, "wait");  // a second before it takes a press; it keeps the focus meanwhile
      setTimeout(() => { if (Date.now() >= continueUntil) setOff(go, false); }, CONTINUE_LOCK_MS + 10);
      $("stopped-title").textContent = view.stop_title || "Stopped";
      go.textContent = view.continue_label || "Continue";
      $("stopped-more").textContent = view.stop_text;
      setNotice("", false);
      announce(`${$("stopped-title").textContent}. ${view.stop_text}`);
      prefs.speak(`${$("stopped-title").textContent}. ${view.stop_text}`);
    }
    if (!stopped) stoppedShownAt = "";
    $("continue").hidden = stopped && view.can_continue === false;  // the run has ended: nothing to go on with
  }

  function renderOpeners() {
    // the display settings are reachable from every screen but a lost link's; pressed again, they close
    $("settings-open").hidden = view === null;
    $("settings-open").setAttribute("aria-expanded", String(settingsOpen));
  }
  function phaseKey() {
    // what the robot shows now: the settings screen gives way when it changes
    if (!view) return "";
    const number = view.phase === "question" ? view.question.number : view.phase === "form" ? view.form.number : "";
    return `${view.phase}:${number}:${view.stopped_by || ""}`;
  }

  // -- how involved: a screen of its own, opened from the header's corner (where no screen
  // change moves it); a level is chosen, then confirmed with "Use this", so no stray or
  // double tap changes the person's setting
  function wantedLevel() {
    const e = view.engagement;
    return e.requested !== null && e.requested !== undefined ? e.requested : e.value;
  }
  function renderInvolve() {
    const e = view.engagement;
    const opener = $("involve-open");
    show("involve-open", e.enabled && (view.phase === "status" || view.phase === "question") && !involveOpen && !settingsOpen);
    opener.textContent = "How involved?";
    opener.setAttribute("aria-label", `Change how involved you are. Now: ${e.words || "not set"}`);
    const levels = $("levels");
    if (!levels.childElementCount) {
      for (const level of e.levels) {
        const b = el("button", { type: "button", className: "quiet" }, level.words);
        b.dataset.value = level.value;
        b.dataset.words = level.words;
        b.addEventListener("click", () => chooseLevel(level));
        levels.appendChild(b);
      }
    }
    const wanted = pendingLevel !== null ? pendingLevel.value : wantedLevel();
    for (const b of levels.children) b.setAttribute("aria-pressed", String(Math.abs(Number(b.dataset.value) - wanted) < 0.125));
    const now = e.words ? `In effect now: ${e.words}.` : "";
    const asked = e.requested !== null && e.requested !== undefined ? " Your new choice applies from the robot's next step." : "";
    $("involve-now").textContent = now + asked;
    const use = $("involve-use");
    const changes = pendingLevel !== null && Math.abs(pendingLevel.value - wantedLevel()) >= 0.125;
    use.textContent = changes ? `Use “${pendingLevel.words}”` : "Use this";
    if (!changes) setOff(use, true, "none");
  }
  function openInvolve() {
    if (!view || !view.engagement.enabled || !(view.phase === "status" || view.phase === "question")) return;
    if (settingsOpen) closeSettings();
    involveOpen = true;
    involveOver = view.phase === "question" ? view.question.number : null;
    pendingLevel = null;
    render(view);
    announce("How involved do you want to be? Choose one, then press the Use button below.");
    window.scrollTo(0, 0);
  }
  function closeInvolve() {
    if (!involveOpen) return;
    involveOpen = false;
    pendingLevel = null;
    show("involve", false);
    // back over the open question: its answers lock again, as for a new screen
    if (view && view.phase === "question" && view.question.number === involveOver) lock(lockMs);
  }
  let useTimer = null;
  function chooseLevel(level) {
    if (!involveOpen) return;
    pendingLevel = level;
    const use = $("involve-use");
    setOff(use, true, "wait");  // the confirming press is a deliberate second one
    clearTimeout(useTimer);
    useTimer = setTimeout(() => { if (pendingLevel === level && Math.abs(level.value - wantedLevel()) >= 0.125) setOff(use, false); },
                          view.lock_ms === undefined ? CONTINUE_LOCK_MS : view.lock_ms);
    renderInvolve();
    setNotice(`Selected: ${level.words}. Press “Use” to change it.`);
  }
  function useLevel() {
    const level = pendingLevel;
    if (!level || isOff($("involve-use"))) return;
    if (send({ type: "g_des", value: level.value })) {
      setNotice(`✓ Changed to “${level.words}”, from the next step.`);
      closeInvolve();
      render(view);
      $("involve-open").focus({ preventScroll: true });
    }
  }

  // -- the person's display: text size, contrast, reading aloud ------------------------------
  function buildSettings() {
    const choices = (parent, options, current, apply) => {
      parent.replaceChildren();
      for (const [label, value] of options) {
        const b = el("button", { type: "button", className: "quiet" }, label);
        b.setAttribute("aria-pressed", String(current() === value));
        b.addEventListener("click", () => {
          if (isOff(b)) return;
          apply(value);
          for (const other of parent.children) other.setAttribute("aria-pressed", String(other === b));
          renderSettings();
          layout();
        });
        parent.appendChild(b);
      }
    };
    choices($("size-choices"), [["Normal", 100], ["Large", 150], ["Largest", 200]], () => prefs.prefs.textSize,
            (v) => prefs.set("textSize", v));
    choices($("contrast-choices"), [["Normal colours", false], ["High contrast", true]], () => prefs.prefs.highContrast,
            (v) => prefs.set("highContrast", v));
    choices($("read-choices"), [["Off", false], ["On", true]], () => prefs.prefs.readAloud,
            (v) => { prefs.set("readAloud", v); if (v) prefs.speak("Questions will be read aloud."); });
    renderSettings();
  }
  function renderSettings() {
    const voice = prefs.hasVoice();
    const on = $("read-choices").children[1];
    if (on) setOff(on, !voice && !prefs.prefs.readAloud, "none");
    $("read-note").textContent = voice ? (prefs.prefs.readAloud ? "Each new question is read aloud." : "")
      : "This tablet has no voice for reading aloud, so questions cannot be read out. The experimenter can read them to you.";
  }
  function openSettings() {
    if (!view) return;
    if (involveOpen) closeInvolve();
    settingsOpen = true;
    settingsOver = phaseKey();
    buildSettings();
    render(view);
    announce("Text, colours and reading aloud. Choose, then press Done.");
    window.scrollTo(0, 0);
  }
  function closeSettings() {
    if (!settingsOpen) return;
    settingsOpen = false;
    show("settings", false);
    // back over the open question or form item: its answers lock again, as for a new screen
    if (view && (view.phase === "question" || view.phase === "form") && phaseKey() === settingsOver) lock(lockMs);
  }

  function tellLast(before) {
    const last = view.last;
    if (!last || (before && before.last && before.last.number === last.number && before.last.outcome === last.outcome)) return;
    if (last.number !== shown && last.number !== sent) return;
    told = last.number;
    if (last.outcome === "answered" && last.by === connection) setNotice(`✓ Answer received: ${plain(last.summary)}. Thank you!`);
    else if (last.outcome === "answered") setNotice("Answered on another tablet.", true);
    else if (last.outcome === "lapsed") setNotice("No answer in time. The robot went on without it.", true);
  }

  function renderQuestion(q) {
    const fresh = q.number !== shown;
    if (fresh) buildQuestion(q);  // (its countdown first: the picture leaves room for it)
    else startCountdown(q);
    if (!fresh && cameBack) lock(q.lock_ms);  // back on screen after a drop: as for a new screen
    cameBack = false;
    showAgain(q);
    // back after a drop: one line on the notice (it takes no room from the question)
    const back = view.back && view.back.question === q.number ? view.back.line : "";
    if (back && backTold !== `${q.number}|${back}`) {
      backTold = `${q.number}|${back}`;
      setNotice(back, true);
      announce(back);
    }
    return fresh;
  }

  // the robot could not use the last answer (the domain's reason, said to the person): ask again
  let againTold = "";
  function showAgain(q) {
    show("q-again", !!q.again);
    $("q-again").textContent = q.again || "";
    const key = q.again ? `${q.number}|${q.again}` : "";
    if (key && key !== againTold) {
      againTold = key;
      marks = []; markSpots = []; cursor = null;
      if (q.form === "points") redraw();
      if (sent === q.number) { sent = null; updateLock(); }
      setNotice("", false);
      announce(q.again);
      prefs.speak(q.again);
    }
  }

  function buildQuestion(q) {
    shown = q.number;
    sent = null;
    marks = [];
    markSpots = [];
    cursor = null;
    angle = q.angle ? Math.min(Math.max(0, q.angle.min), q.angle.max) : null;  // (a kept drawing: restoreDraft)
    const title = `Question ${q.number}` + (q.subject ? ` · ${capital(plain(q.subject))}` : "");
    $("q-title").textContent = title;
    $("q-prompt").textContent = q.prompt;
    show("q-just", q.just_for_you);
    const options = q.form === "choice" ? ` The answers: ${q.options.map(plain).join(", ")}.` : q.form === "yes_no" ? " Yes or no." : "";
    announce(`New question. ${title}. ${q.prompt}` + (q.just_for_you ? " This one is just for you." : ""));
    prefs.speak(`${title}. ${q.prompt}${/[.?!]$/.test(q.prompt) ? "" : "."}${options}`);
    setNotice("", false);  // the last answer's receipt never sits over a new question
    restoreDraft(q);
    const picture = $("q-picture");
    const img = $("q-img");
    picture.hidden = !q.image;
    picture.classList.toggle("drawable", q.form === "points");
    show("q-pad", q.form === "points");
    if (q.image) {
      img.alt = `Picture for: ${q.prompt}`;
      img.src = q.image;
      img.width = q.size[0];
      img.height = q.size[1];
    }
    const context = $("q-context");
    context.hidden = !q.context_image;
    if (q.context_image) {
      $("q-context-img").src = q.context_image;
      $("q-context-img").alt = q.subject ? `The whole plate, with the ${plain(q.subject)} marked` : "The whole plate";
    }
    const controls = $("q-controls");
    controls.replaceChildren();
    $("q-spots").replaceChildren();
    if (q.form === "choice") buildChoices(controls, q.options.map((o) => [capital(plain(o)), o]));
    else if (q.form === "yes_no") buildChoices(controls, [["Yes", true], ["No", false]]);
    else buildDrawing(controls, q);
    liftWait = pointers.size > 0;  // a finger still down from the last screen: count from its lift
    lock(q.lock_ms);
    // and again from the first frame that shows it: on a busy device the page may take a while
    // to draw the question it has built, and the lock is for the person who sees it
    requestAnimationFrame(() => { if (shown === q.number && sent !== shown) lock(q.lock_ms); });
    startCountdown(q);
    window.scrollTo(0, 0);  // a new question is read from its top (its inputs are locked meanwhile)
    layout();
  }

  function lock(ms) {
    lockMs = ms;
    lockedUntil = Date.now() + ms;
    updateLock();
    clearTimeout(lockTimer);
    lockTimer = setTimeout(updateLock, ms + 10);
  }
  function updateLock() {
    const isLocked = locked();
    $("question").classList.toggle("locked", isLocked);
    $("question").classList.toggle("fresh", isLocked && sent !== shown);
    $("form").classList.toggle("locked", isLocked);
    for (const b of $("f-controls").querySelectorAll("button")) {
      const empty = b.dataset.role === "submit" && formValue === null;
      setOff(b, isLocked || empty, empty ? "none" : "wait");
    }
    const area = $("f-controls").querySelector("textarea");
    if (area) area.readOnly = sent === shown;
    const drawing = [...$("q-controls").querySelectorAll("button"), ...$("q-spots").querySelectorAll("button")];
    for (const b of drawing) {
      const empty = (b.dataset.role === "submit" && !ready()) || (b.dataset.role === "undo" && !marks.length)
        || (b.dataset.role === "turn" && !marks.length);
      setOff(b, isLocked || empty, empty ? "none" : "wait");
    }
    const more = $("more-time");
    const q = view && view.question;
    const left = q && view.access ? view.access.more_time.presses - q.more_time : 0;
    setOff(more, isLocked && sent === shown || left <= 0, left <= 0 ? "none" : "wait");
  }

  function buildChoices(parent, choices) {
    const short = choices.every(([label]) => String(label).length <= 12);
    const list = el("div", { className: choices.length >= 4 && short ? "choices many" : "choices" });
    list.setAttribute("role", "group");
    list.setAttribute("aria-label", "Answers");
    for (const [label, value] of choices) {
      const b = el("button", { type: "button" }, label);
      b.addEventListener("click", () => answer(value));
      list.appendChild(b);
    }
    parent.appendChild(list);
  }

  // -- a study's form items: select, then "Save and go on" ------------------------------------
  function buildForm(f) {
    shown = f.number;
    sent = null;
    formValue = null;
    $("f-progress").textContent = [f.title, f.progress].filter(Boolean).join(" · ");
    $("f-prompt").textContent = f.prompt;
    $("f-note").textContent = f.note || "";
    show("f-note", !!f.note);
    buildDemo(f.demo);
    const controls = $("f-controls");
    controls.replaceChildren();
    const anchors = f.anchors || [];
    if (f.kind === "rating") {
      buildSelect(controls, [1, 2, 3, 4, 5].map((n) => [`${n} · ${anchors[n - 1] || ""}`.replace(/ · $/, ""), n]), "ratings");
    } else if (f.kind === "yes_no") {
      buildSelect(controls, [["Yes", true], ["No", false]], "choices");
    } else if (f.kind === "choice") {
      buildSelect(controls, f.options.map((o) => [o, o]), f.options.length >= 4 ? "choices many" : "choices");
    } else if (f.kind === "level" || f.kind === "scale21") {
      buildLevel(controls, f, anchors);
    } else if (f.kind === "text") {
      const area = el("textarea", { id: "f-text", rows: 4, maxLength: 2000 });
      area.setAttribute("aria-label", f.prompt);
      controls.appendChild(area);
      formValue = "";
    }
    if (f.kind === "ready") {
      const go = el("button", { type: "button", className: "big go" }, f.button || "I'm ready. Start");
      go.addEventListener("click", () => sendForm(true));
      controls.appendChild(go);
    } else {
      const row = el("div", { className: "row" });
      if (f.kind === "text") {
        const skip = el("button", { type: "button", className: "quiet" }, "Skip");
        skip.addEventListener("click", () => sendForm(null));
        row.appendChild(skip);
      }
      const save = el("button", { type: "button", className: "go" }, "Save and go on");
      save.dataset.role = "submit";
      save.addEventListener("click", () => {
        if (f.kind === "text") { const text = $("f-text").value.trim(); sendForm(text ? text : null); }
        else if (formValue !== null) sendForm(formValue);
      });
      row.appendChild(save);
      controls.appendChild(row);
    }
    announce(`New question. ${f.progress || ""} ${f.prompt}`);
    prefs.speak(`${f.prompt} ${f.note || ""}`);
    setNotice("", false);
    lock(f.kind === "ready" ? Math.max(f.lock_ms, CONTINUE_LOCK_MS) : f.lock_ms);
    window.scrollTo(0, 0);
  }

  function buildDemo(demo) {
    show("f-demo", !!demo);
    if (!demo) return;
    $("f-demo-prompt").textContent = demo.prompt;
    const img = $("f-demo-img");
    img.hidden = !demo.image;
    if (demo.image) { img.src = demo.image; img.alt = `Example picture for: ${demo.prompt}`; }
    const list = $("f-demo-options");
    list.replaceChildren(...(demo.options || []).map((o) => el("li", {}, capital(plain(o)))));
    list.hidden = !(demo.options || []).length;
  }

  function buildSelect(parent, choices, className) {
    const list = el("div", { className: className });
    list.setAttribute("role", "group");
    list.setAttribute("aria-label", "Answers");
    for (const [label, value] of choices) {
      const b = el("button", { type: "button", className: "quiet" }, label);
      b.setAttribute("aria-pressed", "false");
      b.addEventListener("click", () => {
        if (locked()) return;
        formValue = value;
        for (const other of list.children) other.setAttribute("aria-pressed", String(other === b));
        setNotice(`Selected: ${label}. Then press “Save and go on”.`);
        updateLock();
      });
      list.appendChild(b);
    }
    parent.appendChild(list);
  }

  function buildLevel(parent, f, anchors) {
    const step = f.kind === "scale21" ? 5 : f.step;
    const unit = f.kind === "scale21" ? "" : " %";  // NASA-TLX's scale is 0 to 100 points, not a share
    formValue = f.start;
    const row = el("div", { className: "level" });
    const less = el("button", { type: "button", className: "quiet" }, "− Less");
    const more = el("button", { type: "button", className: "quiet" }, "More +");
    less.setAttribute("aria-label", `Less, by ${step}${unit ? " percent" : ""}`);
    more.setAttribute("aria-label", `More, by ${step}${unit ? " percent" : ""}`);
    const value = el("p", { className: "level-value", id: "f-level" });
    value.setAttribute("aria-live", "polite");
    const set = (v) => { formValue = Math.min(100, Math.max(0, v)); value.textContent = `${formValue}${unit}`; };
    less.addEventListener("click", () => { if (!locked()) set(formValue - step); });
    more.addEventListener("click", () => { if (!locked()) set(formValue + step); });
    row.append(less, value, more);
    parent.appendChild(row);
    if (anchors.length === 2) {
      const ends = el("p", { className: "anchors" });
      ends.append(el("span", {}, `0${unit} = ${anchors[0]}`), el("span", {}, `100${unit} = ${anchors[1]}`));
      parent.appendChild(ends);
    }
    set(f.start);
  }

  function sendForm(value) {
    if (locked() || !view || !view.form) return;
    sent = view.form.number;
    updateLock();
    setNotice("Saving your answer…");
    sendAnswer(view.form.number, value);
  }

  // -- a drawing: numbered spots, a tap, or the arrow keys; named directions for an angle -----
  function wantedPoints() { return view && view.question ? view.question.points : null; }
  function ready() {
    const wanted = wantedPoints();
    return marks.length > 0 && (!wanted || marks.length === wanted);
  }

  function buildDrawing(parent, q) {
    parent.appendChild(el("p", { className: "hint", id: "q-hint" }));
    const pad = $("q-pad");
    pad.setAttribute("aria-label", "Drawing area: move the cursor with the arrow keys (hold Shift for small steps), "
      + "then press Enter or Space to place the point here");
    buildSpots(q);
    if (q.angle) {
      parent.appendChild(el("p", { className: "angle-words", id: "q-angle-words" }));
      const dirs = el("div", { className: "dirs" });
      dirs.setAttribute("role", "group");
      dirs.setAttribute("aria-labelledby", "q-angle-words");
      // the turns say what they do in words a person sees (the symbol only beside them)
      const turn = (symbol, words, label, delta) => {
        const b = el("button", { type: "button", className: "quiet turn" });
        const mark = el("span", { className: "turn-mark" }, symbol);
        mark.setAttribute("aria-hidden", "true");
        const by = el("span", { className: "turn-by" });
        by.append(mark, " 15°");
        const said = el("span", { className: "turn-words" }, words);
        said.dataset.wide = words;
        said.dataset.narrow = words.replace(/^Turn l/, "L").replace(/^Turn r/, "R");
        b.append(said, by);
        b.setAttribute("aria-label", label);
        b.dataset.role = "turn";
        b.addEventListener("click", () => turnBy(delta));
        return b;
      };

      for (const d of q.angle.directions) {
        const b = el("button", { type: "button", className: "quiet dir" });
        b.dataset.role = "turn";
        b.dataset.angle = d.angle;
        b.setAttribute("aria-label", d.label);
        b.title = d.label;
        b.appendChild(arrowIcon(d.angle));
        b.addEventListener("click", () => setAngle(d.angle));
        dirs.appendChild(b);
      }
      // after the directions, in the same grid (each two columns wide): no row more on a phone
      dirs.append(turn("⟲", "Turn left", "Turn left by 15 degrees", ANGLE_STEP),
                  turn("⟳", "Turn right", "Turn right by 15 degrees", -ANGLE_STEP));
      parent.appendChild(dirs);
    }
    const many = !q.points || q.points > 2;  // Clear only where Undo would take many presses
    const edit = el("div", { className: many ? "edit" : "edit two" });
    const undo = el("button", { type: "button", className: "quiet" }, "Undo");
    undo.dataset.role = "undo";
    undo.addEventListener("click", () => { if (!locked()) { marks.pop(); markSpots.pop(); redraw(); } });
    edit.appendChild(undo);
    if (many) {
      const clear = el("button", { type: "button", className: "quiet" }, "Clear");
      clear.dataset.role = "undo";
      clear.addEventListener("click", () => { if (!locked()) { marks = []; markSpots = []; redraw(); } });
      edit.appendChild(clear);
    }
    const submit = el("button", { type: "button", className: "go" }, "Send my drawing");
    submit.dataset.role = "submit";
    submit.addEventListener("click", () => {
      if (!ready()) return;
      const value = { points: marks.map((p) => [p[0], p[1]]) };
      if (angle !== null) value.angle = angle;
      answer(value);
    });
    edit.appendChild(submit);
    parent.appendChild(edit);
    redraw();
  }

  function arrowIcon(a) {
    // a line through the middle with an arrowhead towards angle a (counter-clockwise from the right)
    const ns = "http://www.w3.org/2000/svg";
    const svg = document.createElementNS(ns, "svg");
    svg.setAttribute("viewBox", "-16 -16 32 32");
    svg.setAttribute("aria-hidden", "true");
    svg.setAttribute("focusable", "false");
    const dx = Math.cos(a) * 12, dy = -Math.sin(a) * 12;
    const back = Math.atan2(dy, dx);
    const head = (s) => `${(dx - 7 * Math.cos(back + s)).toFixed(2)} ${(dy - 7 * Math.sin(back + s)).toFixed(2)}`;
    const path = document.createElementNS(ns, "path");
    path.setAttribute("d", `M ${(-dx).toFixed(2)} ${(-dy).toFixed(2)} L ${dx.toFixed(2)} ${dy.toFixed(2)} M ${head(0.5)} L ${dx.toFixed(2)} ${dy.toFixed(2)} L ${head(-0.5)}`);
    svg.appendChild(path);
    return svg;
  }

  function buildSpots(q) {
    const spots = $("q-spots");
    spots.replaceChildren();
    if (!q.candidates) return;
    spots.setAttribute("aria-label", q.candidates_from === "grid" ? "Numbered spots on a grid over the picture"
      : "Numbered spots on the picture");
    q.candidates.forEach(([x, y], i) => {
      const b = el("button", { type: "button", className: "spot" }, String(i + 1));
      b.style.left = `${(x / q.size[0]) * 100}%`;
      b.style.top = `${(y / q.size[1]) * 100}%`;
      b.dataset.spot = i;
      b.setAttribute("aria-pressed", "false");
      b.addEventListener("click", () => chooseSpot(i));
      spots.appendChild(b);
    });
  }

  function chooseSpot(i) {
    const q = view && view.question;
    if (!q || locked() || !q.candidates) return;
    const at = markSpots.indexOf(i);
    if (at >= 0) { marks.splice(at, 1); markSpots.splice(at, 1); redraw(); return; }  // chosen again: taken back
    const [x, y] = q.candidates[i];
    placePoint([x, y], i);
  }

  function placePoint(point, spot) {
    const q = view.question;
    if (q.points && marks.length >= q.points) { marks[marks.length - 1] = point; markSpots[markSpots.length - 1] = spot; }
    else { marks.push(point); markSpots.push(spot); }
    redraw();
  }

  const TWO_PI = 2 * Math.PI;
  function fullTurn() { const a = view.question.angle; return a.max - a.min >= TWO_PI - 1e-9; }
  function turnBy(delta) {
    if (locked() || angle === null) return;
    const q = view.question;
    let next = angle + delta;
    if (fullTurn()) next = Math.atan2(Math.sin(next), Math.cos(next));  // all the way round
    setAngle(Math.min(Math.max(next, q.angle.min), q.angle.max));
  }
  function setAngle(a) {
    if (locked() || angle === null) return;
    angle = a;
    redraw();
  }
  function sameAngle(a, b) { return Math.abs(Math.atan2(Math.sin(a - b), Math.cos(a - b))) < 1e-6; }
  function angleWords() {
    const q = view.question;
    const near = q.angle.directions.reduce((best, d) => {
      const off = Math.abs(Math.atan2(Math.sin(angle - d.angle), Math.cos(angle - d.angle)));
      return !best || off < best.off ? { d, off } : best;
    }, null);
    if (!near) return "";
    const label = near.d.label.toLowerCase();
    return sameAngle(angle, near.d.angle) ? `Now: ${label}.` : `Now: ${Math.round(angle * 180 / Math.PI)}°, near ${label}.`;
  }

  function hintText() {
    const wanted = wantedPoints();
    const n = marks.length;
    const spots = view && view.question && view.question.candidates ? " Or choose a numbered spot." : "";
    const then = angle !== null ? ` ${angleWords()}` : "";
    // (the start and the end in words: the spots' numbers are the spots' own, not the order)
    if (wanted === 2) return n === 0 ? `Tap the picture where to start.${spots}` : n === 1 ? `Now tap where to end.${spots}` : "Both points are placed: the start and the end. Tap again to move the end.";
    if (wanted === 1) return n === 0 ? `Tap the picture to place the point.${spots}` : `Point placed. Tap again to move it.${then}`;
    if (wanted) return `Tap the picture: ${n} of ${wanted} points placed.`;
    return `Tap the picture to place points: ${n} placed.`;
  }

  // -- the drawing kept on this device, by question, until its answer is accepted -------------
  function draftKey(number) { return `${DRAFT}${instance}:${number}`; }
  function saveDraft() {
    const q = view && view.question;
    if (!q || q.number !== shown || q.form !== "points") return;
    try {
      localStorage.setItem(draftKey(q.number), JSON.stringify({ marks, markSpots, angle }));
    } catch (e) { /* storage full or off: the drawing is only in memory */ }
  }
  function restoreDraft(q) {
    // a drawing of this question kept from before a reload; drawings of other questions go
    let kept = null;
    try {
      for (let i = localStorage.length - 1; i >= 0; i--) {
        const key = localStorage.key(i);
        if (key && key.startsWith(DRAFT) && key !== draftKey(q.number)) localStorage.removeItem(key);
      }
      kept = JSON.parse(localStorage.getItem(draftKey(q.number)) || "null");
    } catch (e) { kept = null; }
    if (!kept || q.form !== "points" || !Array.isArray(kept.marks)) return;
    const inside = (p) => Array.isArray(p) && p.length === 2 && p.every(Number.isFinite)
      && p[0] >= 0 && p[1] >= 0 && p[0] <= q.size[0] && p[1] <= q.size[1];
    if (!kept.marks.every(inside) || (q.points && kept.marks.length > q.points)) return;
    marks = kept.marks;
    markSpots = Array.isArray(kept.markSpots) && kept.markSpots.length === marks.length ? kept.markSpots
      : marks.map(() => null);
    if (q.angle && Number.isFinite(kept.angle)) angle = Math.min(Math.max(kept.angle, q.angle.min), q.angle.max);
  }
  function forgetDraft(number) {
    try { localStorage.removeItem(draftKey(number)); } catch (e) { /* nothing kept */ }
  }

  function redraw() {
    saveDraft();
    const hint = $("q-hint");
    if (hint) hint.textContent = hintText();
    const words = $("q-angle-words");
    const q = view && view.question;
    if (words && q && q.angle) {
      // the angle's value is told (in the hint) only once there is an arrow to show it: after the first point
      words.textContent = q.angle.prompt;
      for (const b of words.parentElement.querySelectorAll(".dir")) {
        b.setAttribute("aria-pressed", String(marks.length > 0 && sameAngle(angle, Number(b.dataset.angle))));
      }
    }
    for (const b of $("q-spots").children) {
      const at = markSpots.indexOf(Number(b.dataset.spot));
      b.setAttribute("aria-pressed", String(at >= 0));
      const role = at < 0 ? "" : wantedPoints() === 2 ? (at === 0 ? ", the start" : ", the end") : ", chosen";
      b.setAttribute("aria-label", `Spot ${Number(b.dataset.spot) + 1}${role}`);
      // seen as well as heard: a chosen spot of a two-point answer carries the word under it
      if (at >= 0 && wantedPoints() === 2) b.dataset.role = at === 0 ? "start" : "end";
      else delete b.dataset.role;
    }
    updateLock();
    drawMarks();
  }

  function drawMarks() {
    const q = view && view.question;
    const canvas = $("q-marks");
    const img = $("q-img");
    const w = img.clientWidth, h = img.clientHeight;
    const ratio = window.devicePixelRatio || 1;
    canvas.width = Math.max(1, Math.round(w * ratio));
    canvas.height = Math.max(1, Math.round(h * ratio));
    const ctx = canvas.getContext("2d");
    ctx.setTransform(ratio, 0, 0, ratio, 0, 0);
    ctx.clearRect(0, 0, w, h);
    if (!q || q.form !== "points" || !q.size) return;
    const sx = w / q.size[0], sy = h / q.size[1];
    const screen = marks.map((p) => [p[0] * sx, p[1] * sy]);
    if (screen.length > 1) {
      ctx.strokeStyle = "#1a1a1a"; ctx.lineWidth = 8; ctx.beginPath();
      screen.forEach((p, i) => (i ? ctx.lineTo(p[0], p[1]) : ctx.moveTo(p[0], p[1])));
      ctx.stroke();
      ctx.strokeStyle = "#ffd54a"; ctx.lineWidth = 4; ctx.stroke();
    }
    if (angle !== null && screen.length) {
      const [x, y] = screen[0];
      const len = Math.min(w, h) * 0.28;
      const dx = Math.cos(angle) * len, dy = -Math.sin(angle) * len;
      ctx.strokeStyle = "#e6007a"; ctx.lineWidth = 5; ctx.beginPath();
      ctx.moveTo(x - dx, y - dy); ctx.lineTo(x + dx, y + dy); ctx.stroke();
      const ax = x + dx, ay = y + dy, back = Math.atan2(dy, dx);
      ctx.beginPath(); ctx.moveTo(ax, ay);
      ctx.lineTo(ax - 16 * Math.cos(back - 0.45), ay - 16 * Math.sin(back - 0.45));
      ctx.lineTo(ax - 16 * Math.cos(back + 0.45), ay - 16 * Math.sin(back + 0.45));
      ctx.closePath(); ctx.fillStyle = "#e6007a"; ctx.fill();
    }
    screen.forEach((p, i) => {
      if (markSpots[i] !== null && markSpots[i] !== undefined) return;  // its spot's button shows it
      ctx.beginPath(); ctx.arc(p[0], p[1], 17, 0, 2 * Math.PI);
      ctx.fillStyle = "#ffd54a"; ctx.fill();
      ctx.lineWidth = 3; ctx.strokeStyle = "#1a1a1a"; ctx.stroke();
      ctx.fillStyle = "#1a1a1a"; ctx.font = "bold 18px system-ui, sans-serif";
      ctx.textAlign = "center"; ctx.textBaseline = "middle";
      if (wantedPoints() === 2) {  // the start and the end in words, under the mark (not numbers, which the spots have)
        const word = i === 0 ? "start" : "end";
        ctx.fillText(i === 0 ? "S" : "E", p[0], p[1] + 1);
        ctx.font = "bold 16px system-ui, sans-serif";
        ctx.lineWidth = 5; ctx.strokeStyle = "#ffffff"; ctx.strokeText(word, p[0], p[1] + 32);
        ctx.fillStyle = "#1a1a1a"; ctx.fillText(word, p[0], p[1] + 32);
      } else {
        ctx.fillText(String(i + 1), p[0], p[1] + 1);
      }
    });
    if (cursor && document.activeElement === $("q-pad")) {
      // the keyboard's cursor: a ring with a cross, dark inside light, seen on any picture
      const [cx, cy] = [cursor[0] * sx, cursor[1] * sy];
      for (const [color, width] of [["#ffffff", 7], ["#1a1a1a", 3]]) {
        ctx.strokeStyle = color; ctx.lineWidth = width; ctx.beginPath();
        ctx.arc(cx, cy, 14, 0, 2 * Math.PI);
        ctx.moveTo(cx - 24, cy); ctx.lineTo(cx - 6, cy); ctx.moveTo(cx + 6, cy); ctx.lineTo(cx + 24, cy);
        ctx.moveTo(cx, cy - 24); ctx.lineTo(cx, cy - 6); ctx.moveTo(cx, cy + 6); ctx.lineTo(cx, cy + 24);
        ctx.stroke();
      }
    }
  }

  function tap(event) {
    const q = view && view.question;
    if (!q || q.form !== "points" || locked()) return;
    const img = $("q-img");
    const box = img.getBoundingClientRect();
    const x = (event.clientX - box.left) / box.width * q.size[0];
    const y = (event.clientY - box.top) / box.height * q.size[1];
    if (x < 0 || y < 0 || x > q.size[0] || y > q.size[1]) return;
    placePoint([Math.round(x * 10) / 10, Math.round(y * 10) / 10], null);
  }

  function padKey(event) {
    // the arrow keys move the cursor over the picture; Enter or Space places the point there
    const q = view && view.question;
    if (!q || q.form !== "points") return;
    const moves = { ArrowLeft: [-1, 0], ArrowRight: [1, 0], ArrowUp: [0, -1], ArrowDown: [0, 1] };
    if (!cursor) cursor = marks.length ? marks[marks.length - 1].slice() : [q.size[0] / 2, q.size[1] / 2];
    if (moves[event.key]) {
      event.preventDefault();
      const share = event.shiftKey ? CURSOR_FINE : CURSOR_STEP;
      const [mx, my] = moves[event.key];
      cursor = [Math.min(q.size[0], Math.max(0, cursor[0] + mx * share * q.size[0])),
                Math.min(q.size[1], Math.max(0, cursor[1] + my * share * q.size[1]))];
      $("cursor-state").textContent = `Cursor ${Math.round(cursor[0] / q.size[0] * 100)} % across, `
        + `${Math.round(cursor[1] / q.size[1] * 100)} % down.`;
      drawMarks();
    } else if (event.key === "Enter" || event.key === " ") {
      event.preventDefault();
      if (locked()) return;
      placePoint([Math.round(cursor[0] * 10) / 10, Math.round(cursor[1] * 10) / 10], null);
      $("cursor-state").textContent = `Point placed at ${Math.round(cursor[0] / q.size[0] * 100)} % across, `
        + `${Math.round(cursor[1] / q.size[1] * 100)} % down.`;
    }
  }

  function fitTurns() {
    // the turns take two columns each ("Turn left") unless that needs a row more than one
    // column each ("Left"): the picture keeps the room
    const dirs = $("q-controls").querySelector(".dirs");
    if (!dirs) return;
    const cols = getComputedStyle(dirs).gridTemplateColumns.split(" ").filter(Boolean).length || 1;
    const n = dirs.querySelectorAll(".dir").length;
    const wide = Math.ceil((n + 4) / cols) <= Math.ceil((n + 2) / cols);
    dirs.classList.toggle("narrow", !wide);
    for (const w of dirs.querySelectorAll(".turn-words")) w.textContent = wide ? w.dataset.wide : w.dataset.narrow;
  }

  function layout() {
    // The picture fills the width it has and leaves room, under it (upright) or beside it
    // (sideways), for every control of the question above the Stop bar.
    const q = view && view.question;
    if (!q || !q.size || $("question").hidden) return;
    fitTurns();
    const picture = $("q-picture");
    const landscape = window.innerWidth >= 900 && window.innerWidth > window.innerHeight;
    const main = $("main").clientWidth - 32;
    const maxWidth = landscape ? main * 0.58 : main;
    const top = picture.getBoundingClientRect().top + window.scrollY;
    const stopBar = document.querySelector(".stopbar").offsetHeight;
    const below = landscape ? 0 : $("q-controls").offsetHeight + 12;
    const maxHeight = Math.max(170, window.innerHeight - top - below - stopBar - 14);
    const scale = Math.min(maxWidth / q.size[0], maxHeight / q.size[1]);
    picture.style.width = `${Math.floor(q.size[0] * scale)}px`;
    picture.style.height = `${Math.floor(q.size[1] * scale)}px`;
    drawMarks();
  }

  function answer(value) {
    const q = view && view.question;
    if (!q || locked()) return;
    sent = q.number;
    updateLock();
    setNotice("Sending your answer…");
    if (!sendAnswer(q.number, value)) { sent = null; updateLock(); }
  }
  function sendAnswer(number, value) {
    // an answer (a question's or a form item's), kept with its key until its ack comes: a link
    // that carried nothing since it was sent (it went just then) has it sent again (sendAgain)
    answers += 1;
    const key = `${connection}.${answers}.${Date.now().toString(36)}`;
    const message = { type: "answer", number: number, value: value, key: key };
    pending = { number: number, message: message };
    if (send(message)) return true;
    pending = null;
    return false;
  }
  function sendAgain() {
    // the first view after a reconnection: the answer that had no ack goes again, once, if its
    // question (or form item) is still open; else it is forgotten (the view tells what became of it)
    resend = false;
    const p = pending;
    const open = !!p && ((view.phase === "question" && view.question.number === p.number)
                         || (view.phase === "form" && view.form.number === p.number));
    if (open && send(p.message)) return;
    pending = null;
    if (p && sent === p.number) { sent = null; updateLock(); }
  }

  function acknowledged(message) {
    if (!message.for && pending && pending.number === message.number) pending = null;  // (an answer's ack)
    if (message.for === "more_time") {
      if (message.result === "added") setNotice(`✓ More time: ${Math.round(view.access.more_time.add_s)} s added.`);
      else if (message.result === "no more") setNotice("No more time can be added to this question.", true);
      return;
    }
    if (message.for === "stop" || message.for === "continue" || message.for === "g_des") {
      if (typeof message.result === "string" && message.result.startsWith("invalid")) setNotice("That choice was not understood.", true);
      if (typeof message.result === "string" && message.result.startsWith("refused: ")) setNotice(capital(message.result.slice(9)) + ".", true);
      if (message.for === "stop" && message.result === "already stopped" && view && view.back) {
        setNotice("The robot is already waiting. It will not move until you press Go on.", true);
      }
      return;
    }
    if (message.result === "accepted") {
      forgetDraft(message.number);
      if (view && view.form && view.form.number === message.number) setNotice("✓ Saved. Thank you!");
      // (an ack that comes after the next question is drawn says nothing over it: the view told the outcome)
      else if (told !== message.number && !(view && view.phase === "question" && view.question.number !== message.number)) {
        setNotice("✓ Answer received. Thank you!");
      }
    } else if (typeof message.result === "string" && message.result.startsWith("again: ")) {
      if (sent === message.number) { sent = null; updateLock(); }  // (the view shows why and asks again)
    } else if (message.result === "stale") {
      setNotice("That question had already closed. Nothing was changed.", true);
    } else if (message.result === "stopped") {
      setNotice("The robot is stopped. Press Continue first.", true);
      if (sent === message.number) { sent = null; updateLock(); }
    } else {
      setNotice("That answer was not understood. Please try again.", true);
      if (sent === message.number) { sent = null; updateLock(); }
    }
  }

  // -- time the person controls: a countdown, a warning before the lapse, "More time" ---------
  function startCountdown(q) {
    stopCountdown();
    const box = $("q-countdown");
    if (q.remaining_s === null || q.remaining_s === undefined) { show("q-time", false); return; }
    const end = Date.now() + q.remaining_s * 1000;
    const warnS = view.access ? view.access.warn_s : 20;
    const tick = () => {
      const left = q.paused ? Math.ceil(q.remaining_s) : Math.max(0, Math.ceil((end - Date.now()) / 1000));
      const warning = !q.paused && left <= warnS;
      box.classList.toggle("warning", warning);
      box.textContent = q.paused ? `Time left to answer: ${left} s (paused while the robot is stopped).`
        : warning ? `Time left to answer: ${left} s. Press “More time” if you need it.`
          : `Time left to answer: ${left} s. Then the robot goes on without it.`;
      const key = `${q.number}|${q.more_time}`;
      if (warning && warned !== key) {
        warned = key;
        announce(`Only ${left} seconds left to answer. Press More time if you need more.`);
      }
    };
    show("q-time", true);
    updateLock();
    tick();
    countdownTimer = setInterval(tick, 1000);
  }
  function stopCountdown() {
    if (countdownTimer) clearInterval(countdownTimer);
    countdownTimer = null;
    show("q-time", false);
  }
  function moreTime() {
    const q = view && view.question;
    if (!q || isOff($("more-time"))) return;
    send({ type: "more_time", number: q.number });
  }

  // -- focus: every screen's first control, never the page's body -----------------------------
  function currentScreen() {
    for (const id of ["lost", "settings", "involve", "stopped", "done", "form", "question", "waiting"]) if (!$(id).hidden) return id;
    return "waiting";
  }
  function firstControl(id) {
    if (id === "question") {
      const spot = $("q-spots").querySelector("button");
      if (spot && seen(spot)) return spot;
      if (seen($("q-pad"))) return $("q-pad");
      return $("q-controls").querySelector("button") || $("q-title");
    }
    if (id === "form") {
      const first = $("f-controls").querySelector("button, textarea");
      // a text box takes the focus only from keys: on a touch screen it would open the keyboard
      if (first && first.tagName === "TEXTAREA" && lastInput !== "key") return $("f-prompt");
      return first || $("f-prompt");
    }
    if (id === "stopped") return $("continue").hidden ? $("stopped-title") : $("continue");
    if (id === "involve") return $("levels").querySelector('[aria-pressed="true"]') || $("levels").firstElementChild;
    if (id === "settings") return $("size-choices").querySelector('[aria-pressed="true"]') || $("settings-done");
    return $(`${id}-title`);
  }
  function settle(id, fresh) {
    // after every change: a new screen focuses its first control; a focus that was lost
    // (its control went away or was hidden) goes there too
    const key = id === "question" || id === "form" ? `${id}:${shown}` : id;
    const changed = key !== screenKey;
    screenKey = key;
    const active = document.activeElement;
    if (fresh || changed || !active || active === document.body || !seen(active)) {
      const target = firstControl(id);
      if (target) {
        target.focus({ preventScroll: true });
        // in view, and above the Stop bar (large text may need the page scrolled to it)
        const box = target.getBoundingClientRect();
        const stopTop = document.querySelector(".stopbar").getBoundingClientRect().top;
        if (box.bottom > stopTop || box.top < 0) target.scrollIntoView({ block: "nearest" });
      }
    }
    if (changed || fresh) scan.restart();
  }

  // -- switch scanning -----------------------------------------------------------------------
  function scanItems() {
    const items = [];
    const stop = $("stop");
    if (!stop.disabled && seen(stop)) items.push(stop);
    const section = $(currentScreen());
    for (const c of section.querySelectorAll("button, textarea")) {
      if (seen(c) && !c.dataset.unavailable) items.push(c);
    }
    for (const id of ["involve-open", "settings-open"]) if (seen($(id))) items.push($(id));
    return items;
  }
  function setupScan(access) {
    const config = access ? JSON.stringify(access.scan) : "";
    if (!access || config === scanConfig) return;
    scanConfig = config;
    scan = window.TabletScan.create({ ...access.scan, items: scanItems,
                                      announce: (text) => { $("scan-state").textContent = text; } });
    if (scan.on) {
      document.documentElement.dataset.scan = access.scan.mode;
      announce(scan.describe());
      setTimeout(() => scan.restart(), 0);
    }
  }

  // -- keys ------------------------------------------------------------------------------------
  function pressStop() {
    const stop = $("stop");
    if (!stop.disabled) stop.click();
    else if (!linkUp && !finished()) setNotice("Not connected: call the experimenter.", true);
  }
  function onKey(event) {
    lastInput = "key";
    const stopKey = view && view.access ? view.access.stop_key : "Escape";
    if (event.key === stopKey) {
      // Stop from anywhere, whatever has the focus or is being scanned
      event.preventDefault();
      if (event.type === "keydown" && !event.repeat) pressStop();
      return;
    }
    if (scan.handleKey(event)) return;
    if (event.type === "keydown" && document.activeElement === $("q-pad")) padKey(event);
  }

  // -- wiring ------------------------------------------------------------------------------
  // a control that is off (aria-disabled) takes no press, whatever its own handler would do
  document.addEventListener("click", (e) => {
    const b = e.target.closest ? e.target.closest("button") : null;
    if (b && isOff(b)) { e.preventDefault(); e.stopImmediatePropagation(); }
  }, true);
  document.addEventListener("keydown", onKey, true);
  document.addEventListener("keyup", (e) => { if (e.key !== "Escape") scan.handleKey(e); }, true);
  document.addEventListener("focusin", (e) => { scan.follow(e.target); if (e.target === $("q-pad")) drawMarks(); });
  document.addEventListener("focusout", (e) => { if (e.target === $("q-pad")) setTimeout(drawMarks, 0); });
  $("q-pad").addEventListener("click", tap);
  $("q-img").addEventListener("load", layout);
  window.addEventListener("resize", layout);
  $("stop").addEventListener("click", () => {
    if (send({ type: "stop" })) setNotice("Stopping the robot…", true);
  });
  $("continue").addEventListener("click", () => {
    if (Date.now() >= continueUntil) send({ type: "continue" });
  });
  $("more-time").addEventListener("click", moreTime);
  $("involve-open").addEventListener("click", openInvolve);
  $("settings-open").addEventListener("click", () => { if (settingsOpen) $("settings-done").click(); else openSettings(); });
  $("settings-done").addEventListener("click", () => {
    closeSettings();
    if (view) render(view);
    layout();
    // back at the top of the screen it was opened over (at the largest text the settings scroll
    // far down; the person should not have to scroll back up to their question), "Aa" in view
    window.scrollTo(0, 0);
    $("settings-open").focus({ preventScroll: true });
  });
  prefs.onVoices(() => { if (settingsOpen) renderSettings(); });
  setInterval(checkLink, 100);
  $("involve-back").addEventListener("click", () => {
    closeInvolve(); setNotice("", false); if (view) render(view);
    $("involve-open").focus({ preventScroll: true });
  });
  $("involve-use").addEventListener("click", useLevel);
  // which fingers are down: a question that appears under one stays locked until it lifts
  document.addEventListener("pointerdown", (e) => { pointers.add(e.pointerId); lastInput = "pointer"; }, true);
  const lifted = (e) => {
    pointers.delete(e.pointerId);
    if (liftWait && pointers.size === 0) { liftWait = false; lock(lockMs); }
  };
  document.addEventListener("visibilitychange", visibility);
  document.addEventListener("pointerup", lifted, true);
  document.addEventListener("pointercancel", lifted, true);
  connect();
})();
