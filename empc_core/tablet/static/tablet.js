// The participant's tablet. The server pushes the whole view over a WebSocket whenever it
// changes; this page draws it and sends back answers (naming the question's number), Stop,
// Continue and the chosen engagement. Every answer input locks for `lock_ms` after a new
// question appears (counted from the moment the finger lifts, when one was down) and after it
// has been sent once, so a tap meant for something else never answers this question.
//
// Liveness: the page pings every `heartbeat_s`; when it hears nothing for `link_timeout_s`
// the link is lost: the page says so, shows no Stop that looks active, and reconnects with
// backoff (the server, hearing nothing, holds the robot). A reconnection re-syncs the whole
// view; a server that restarted (another `instance`) starts the page afresh.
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
  const ANGLE_STEP = Math.PI / 12; // 15 degrees per tap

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
  const pointers = new Set(); // pointers down now
  let liftWait = false;      // a new question appeared under a finger: lock again from its lift
  let view = null;
  let shown = null;          // number of the question on screen
  let lockedUntil = 0;
  let sent = null;           // number of the question whose answer was sent
  let marks = [];
  let angle = null;
  let countdownTimer = null;
  let lockTimer = null;
  let retryMs = 250;
  const RETRY_MAX_MS = 2000;
  let stoppedShownAt = "";   // the stop (who | why) whose screen is shown
  let told = null;           // number of the question whose outcome the notice tells
  let formValue = null;      // the form item's selected answer, sent by "Save and go on"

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
  function drop(ws) {
    // the link is gone (closed, or silent for too long): forget this socket and try again
    ws.onopen = ws.onmessage = ws.onclose = null;
    try { ws.close(); } catch (e) { /* already closing */ }
    if (socket === ws) socket = null;
    linkDown();
    setTimeout(connect, retryMs);
    retryMs = Math.min(retryMs * 2, RETRY_MAX_MS);
  }
  function heartbeat() {
    if (socket && socket.readyState === WebSocket.OPEN) socket.send('{"type":"ping"}');
  }
  function checkLink() {
    // every 100 ms: a link silent for link_timeout_s is lost, though it never closed
    if (linkUp && socket && Date.now() - lastHeard > linkTimeoutMs) drop(socket);
  }
  function send(message) {
    if (linkUp && socket && socket.readyState === WebSocket.OPEN) { socket.send(JSON.stringify(message)); return true; }
    setNotice("Not connected: this tablet cannot reach the robot. Call the experimenter.", true);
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
      return;
    }
    if (message.type === "view") { render(message); return; }
    if (message.type === "ack") { acknowledged(message); }
  }
  function restart() {
    // another server (the study command restarted): nothing on screen belongs to it
    shown = null; sent = null; told = null; view = null; formValue = null; pendingLevel = null;
    $("q-controls").replaceChildren();
    $("f-controls").replaceChildren();
  }
  function linkDown() {
    const wasUp = linkUp;
    linkUp = false;
    clearInterval(pingTimer);
    if (view && view.phase === "done") {  // finished: nothing to stop, nothing to worry about
      setStatus(view.status.text);
      return;
    }
    if (!everConnected) { setStatus("Connecting to the robot…"); return; }
    setStatus("Not connected");
    for (const id of ["waiting", "question", "form", "stopped", "done", "involve"]) show(id, false);
    show("involve-open", false);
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
    if (wasUp) announce("Connection lost. " + $("lost-more").textContent);
  }

  // -- small helpers -----------------------------------------------------------------------
  function setStatus(text) { $("status").textContent = text; }
  function setNotice(text, warn) {
    const notice = $("notice");
    notice.textContent = text;
    notice.classList.toggle("warn", !!warn);
  }
  function announce(text) { $("announce").textContent = text; }
  function show(id, visible) { $(id).hidden = !visible; }
  function capital(text) { return text ? text.charAt(0).toUpperCase() + text.slice(1) : text; }
  function plain(text) { return String(text).replace(/[_-]+/g, " "); }
  let lockMs = 0;
  function locked() { return liftWait || Date.now() < lockedUntil || sent === shown; }

  // -- drawing the view --------------------------------------------------------------------
  function render(next) {
    const before = view;
    view = next;
    $("stop").classList.remove("offline");
    show("lost", false);
    setStatus(view.status.text);
    // the involvement screen gives way to anything the robot needs now: a new question, a
    // Stop, a form, the end (it may be opened over the open question, and goes back to it)
    const open = view.phase === "question" ? view.question.number : null;
    if (involveOpen && (!(view.phase === "status" || view.phase === "question") || !view.engagement.enabled
                        || (open !== null && open !== involveOver))) closeInvolve();
    show("waiting", view.phase === "status" && !involveOpen);
    show("question", view.phase === "question" && !involveOpen);
    show("form", view.phase === "form");
    show("stopped", view.phase === "stopped");
    show("done", view.phase === "done");
    show("involve", involveOpen);
    $("waiting-title").textContent = view.status.text;
    if (view.phase === "done") $("done-title").textContent = view.status.text;
    $("waiting-more").textContent = view.phase === "status" ? "The robot will ask you when it needs you." : "";
    renderStop();
    renderInvolve();
    tellLast(before);
    if (view.phase === "form") { if (view.form.number !== shown) buildForm(view.form); }
    else if (view.phase === "question") renderQuestion(view.question);
    else if (view.phase !== "stopped") stopCountdown();
  }

  function renderStop() {
    const stop = $("stop");
    const stopped = view.phase === "stopped";
    stop.textContent = view.phase === "done" ? "Finished" : stopped ? (view.start ? "Not started" : "Stopped") : "Stop";
    stop.disabled = stopped || !view.can_stop;
    stop.setAttribute("aria-label", stopped ? (view.start ? "The robot has not started" : "The robot is stopped")
      : view.phase === "done" ? "The robot has finished" : "Stop the robot");
    const key = stopped ? `${view.stopped_by}|${view.stop_reason}` : "";
    if (stopped && stoppedShownAt !== key) {
      stoppedShownAt = key;
      const go = $("continue");
      go.disabled = true;
      setTimeout(() => { go.disabled = false; }, CONTINUE_LOCK_MS);
      $("stopped-title").textContent = view.start ? "Ready when you are" : "Stopped";
      go.textContent = view.start ? "Start" : "Continue";
      $("stopped-more").textContent = view.stop_text;
      setNotice("", false);
      announce((view.start ? "Ready. " : "Stopped. ") + view.stop_text);
    }
    if (!stopped) stoppedShownAt = "";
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
    show("involve-open", e.enabled && (view.phase === "status" || view.phase === "question") && !involveOpen);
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
    if (!changes) use.disabled = true;
  }
  function openInvolve() {
    if (!view || !view.engagement.enabled || !(view.phase === "status" || view.phase === "question")) return;
    involveOpen = true;
    involveOver = view.phase === "question" ? view.question.number : null;
    pendingLevel = null;
    render(view);
    announce("How involved do you want to be? Choose one, then press Use this.");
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
    use.disabled = true;  // the confirming tap is a deliberate second one
    clearTimeout(useTimer);
    useTimer = setTimeout(() => { if (pendingLevel === level && Math.abs(level.value - wantedLevel()) >= 0.125) use.disabled = false; },
                          view.lock_ms === undefined ? CONTINUE_LOCK_MS : view.lock_ms);
    renderInvolve();
    setNotice(`Selected: ${level.words}. Press “Use ${level.words}” to change it.`);
  }
  function useLevel() {
    const level = pendingLevel;
    if (!level || $("involve-use").disabled) return;
    if (send({ type: "g_des", value: level.value })) {
      setNotice(`You chose: ${level.words}. The robot uses it from its next step.`);
      closeInvolve();
      render(view);
    }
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
    if (q.number !== shown) buildQuestion(q);
    startCountdown(q);
  }

  function buildQuestion(q) {
    shown = q.number;
    sent = null;
    marks = [];
    angle = q.angle ? Math.min(Math.max(0, q.angle.min), q.angle.max) : null;
    const title = `Question ${q.number}` + (q.subject ? ` · ${capital(plain(q.subject))}` : "");
    $("q-title").textContent = title;
    $("q-prompt").textContent = q.prompt;
    show("q-just", q.just_for_you);
    announce(`New question. ${title}. ${q.prompt}` + (q.just_for_you ? " This one is just for you." : ""));
    const picture = $("q-picture");
    const img = $("q-img");
    picture.hidden = !q.image;
    picture.classList.toggle("drawable", q.kind === "points");
    if (q.image) {
      img.alt = q.kind === "points" ? `Picture for: ${q.prompt}. Tap it to mark the points.` : `Picture for: ${q.prompt}`;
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
    if (q.kind === "choice") buildChoices(controls, q.options.map((o) => [capital(plain(o)), o]));
    else if (q.kind === "yes_no") buildChoices(controls, [["Yes", true], ["No", false]]);
    else buildDrawing(controls, q);
    liftWait = pointers.size > 0;  // a finger still down from the last screen: count from its lift
    lock(q.lock_ms);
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
      b.disabled = isLocked || (b.dataset.role === "submit" && formValue === null);
    }
    const area = $("f-controls").querySelector("textarea");
    if (area) area.disabled = sent === shown;
    for (const b of $("q-controls").querySelectorAll("button")) {
      if (b.dataset.role === "submit") b.disabled = isLocked || !ready();
      else if (b.dataset.role === "undo") b.disabled = isLocked || !marks.length;
      else b.disabled = isLocked;
    }
  }

  function buildChoices(parent, choices) {
    const short = choices.every(([label]) => String(label).length <= 12);
    const list = el("div", { className: choices.length >= 4 && short ? "choices many" : "choices" });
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
      const area = el("textarea", { id: "f-text", rows: 5, maxLength: 2000 });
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
        else sendForm(formValue);
      });
      row.appendChild(save);
      controls.appendChild(row);
    }
    announce(`New question. ${f.progress || ""} ${f.prompt}`);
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
        setNotice(`Selected: ${label}. Press "Save and go on" when you are sure.`);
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
    send({ type: "answer", number: view.form.number, value: value });
  }

  function wantedPoints() { return view && view.question ? view.question.points : null; }
  function ready() {
    const wanted = wantedPoints();
    return marks.length > 0 && (!wanted || marks.length === wanted);
  }

  function buildDrawing(parent, q) {
    parent.appendChild(el("p", { className: "hint", id: "q-hint" }));
    if (q.angle) {
      parent.appendChild(el("p", { className: "angle-words", id: "q-angle-words" }));
      const turn = el("div", { className: "row" });
      const left = el("button", { type: "button", className: "quiet" }, "⟲ Turn left");
      const right = el("button", { type: "button", className: "quiet" }, "Turn right ⟳");
      left.setAttribute("aria-label", "Turn the angle left by 15 degrees");
      right.setAttribute("aria-label", "Turn the angle right by 15 degrees");
      left.addEventListener("click", () => turnBy(ANGLE_STEP));
      right.addEventListener("click", () => turnBy(-ANGLE_STEP));
      turn.append(left, right);
      parent.appendChild(turn);
    }
    const edit = el("div", { className: "row" });
    const undo = el("button", { type: "button", className: "quiet" }, "Undo");
    undo.dataset.role = "undo";
    const clear = el("button", { type: "button", className: "quiet" }, "Clear");
    undo.addEventListener("click", () => { if (!locked()) { marks.pop(); redraw(); } });
    clear.addEventListener("click", () => { if (!locked()) { marks = []; redraw(); } });
    edit.append(undo, clear);
    parent.appendChild(edit);
    const submit = el("button", { type: "button", className: "go" }, "Send my drawing");
    submit.dataset.role = "submit";
    submit.addEventListener("click", () => {
      if (!ready()) return;
      const value = { points: marks.map((p) => [p[0], p[1]]) };
      if (angle !== null) value.angle = angle;
      answer(value);
    });
    parent.appendChild(submit);
    redraw();
  }

  function turnBy(delta) {
    if (locked() || angle === null) return;
    const q = view.question;
    angle = Math.min(Math.max(angle + delta, q.angle.min), q.angle.max);
    redraw();
  }

  function hintText() {
    const wanted = wantedPoints();
    const n = marks.length;
    if (wanted === 2) return n === 0 ? "Tap the picture where to start (1)." : n === 1 ? "Now tap where to end (2)." : "Both points are placed. Tap again to move the end.";
    if (wanted === 1) return n === 0 ? "Tap the picture to place the point." : "Point placed. Tap again to move it.";
    if (wanted) return `Tap the picture: ${n} of ${wanted} points placed.`;
    return `Tap the picture to place points: ${n} placed.`;
  }

  function redraw() {
    const hint = $("q-hint");
    if (hint) hint.textContent = hintText();
    const words = $("q-angle-words");
    if (words && angle !== null) {
      const deg = Math.round(angle * 180 / Math.PI);
      words.textContent = `The arrow on the picture shows the angle: ${deg}°. Turn it with the buttons below.`;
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
    if (!q || q.kind !== "points" || !q.size) return;
    const sx = w / q.size[0], sy = h / q.size[1];
    const screen = marks.map((p) => [p[0] * sx, p[1] * sy]);
    if (screen.length > 1) {
      ctx.strokeStyle = "#ffd54a"; ctx.lineWidth = 4; ctx.beginPath();
      screen.forEach((p, i) => (i ? ctx.lineTo(p[0], p[1]) : ctx.moveTo(p[0], p[1])));
      ctx.stroke();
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
      ctx.beginPath(); ctx.arc(p[0], p[1], 17, 0, 2 * Math.PI);
      ctx.fillStyle = "#ffd54a"; ctx.fill();
      ctx.lineWidth = 3; ctx.strokeStyle = "#1a1a1a"; ctx.stroke();
      ctx.fillStyle = "#1a1a1a"; ctx.font = "bold 18px system-ui, sans-serif";
      ctx.textAlign = "center"; ctx.textBaseline = "middle"; ctx.fillText(String(i + 1), p[0], p[1] + 1);
    });
  }

  function tap(event) {
    const q = view && view.question;
    if (!q || q.kind !== "points" || locked()) return;
    const img = $("q-img");
    const box = img.getBoundingClientRect();
    const x = (event.clientX - box.left) / box.width * q.size[0];
    const y = (event.clientY - box.top) / box.height * q.size[1];
    if (x < 0 || y < 0 || x > q.size[0] || y > q.size[1]) return;
    const point = [Math.round(x * 10) / 10, Math.round(y * 10) / 10];
    if (q.points && marks.length >= q.points) marks[marks.length - 1] = point;
    else marks.push(point);
    redraw();
  }

  function layout() {
    // The picture fills the width it has, and leaves room for the prompt and the Stop bar.
    const q = view && view.question;
    if (!q || !q.size) return;
    const picture = $("q-picture");
    const landscape = window.innerWidth >= 900 && window.innerWidth > window.innerHeight;
    const main = $("main").clientWidth - 32;
    const maxWidth = landscape ? main * 0.58 : main;
    const top = picture.getBoundingClientRect().top + window.scrollY;
    const stopBar = document.querySelector(".stopbar").offsetHeight;
    // Upright, a choice's answers stay in view under the picture; a drawing takes the width.
    const below = landscape || q.kind === "points" ? 0 : $("q-controls").offsetHeight + 14;
    const maxHeight = Math.max(170, window.innerHeight - top - below - stopBar - 16);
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
    send({ type: "answer", number: q.number, value: value });
  }

  function acknowledged(message) {
    if (message.for === "stop" || message.for === "continue" || message.for === "g_des") {
      if (typeof message.result === "string" && message.result.startsWith("invalid")) setNotice("That choice was not understood.", true);
      if (typeof message.result === "string" && message.result.startsWith("refused: ")) setNotice(capital(message.result.slice(9)) + ".", true);
      return;
    }
    if (message.result === "accepted") {
      if (view && view.form && view.form.number === message.number) setNotice("✓ Saved. Thank you!");
      else if (told !== message.number) setNotice("✓ Answer received. Thank you!");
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

  function startCountdown(q) {
    stopCountdown();
    const box = $("q-countdown");
    if (q.remaining_s === null || q.remaining_s === undefined) { box.hidden = true; return; }
    const end = Date.now() + q.remaining_s * 1000;
    const tick = () => {
      const left = q.paused ? Math.ceil(q.remaining_s) : Math.max(0, Math.ceil((end - Date.now()) / 1000));
      box.textContent = q.paused ? `Time left to answer: ${left} s (paused while the robot is stopped).`
        : `Time left to answer: ${left} s. The robot goes on without an answer after that.`;
    };
    box.hidden = false;
    tick();
    countdownTimer = setInterval(tick, 1000);
  }
  function stopCountdown() {
    if (countdownTimer) clearInterval(countdownTimer);
    countdownTimer = null;
    $("q-countdown").hidden = true;
  }

  // -- wiring ------------------------------------------------------------------------------
  $("q-marks").addEventListener("click", tap);
  $("q-img").addEventListener("load", layout);
  window.addEventListener("resize", layout);
  $("stop").addEventListener("click", () => {
    if (send({ type: "stop" })) setNotice("Stopping the robot…", true);
  });
  $("continue").addEventListener("click", () => {
    if (!$("continue").disabled) send({ type: "continue" });
  });
  $("involve-open").addEventListener("click", openInvolve);
  setInterval(checkLink, 100);
  $("involve-back").addEventListener("click", () => { closeInvolve(); setNotice("", false); if (view) render(view); });
  $("involve-use").addEventListener("click", useLevel);
  // which fingers are down: a question that appears under one stays locked until it lifts
  document.addEventListener("pointerdown", (e) => { pointers.add(e.pointerId); }, true);
  const lifted = (e) => {
    pointers.delete(e.pointerId);
    if (liftWait && pointers.size === 0) { liftWait = false; lock(lockMs); }
  };
  document.addEventListener("pointerup", lifted, true);
  document.addEventListener("pointercancel", lifted, true);
  connect();
})();
