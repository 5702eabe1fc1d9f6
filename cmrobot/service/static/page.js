// The cmrobot page: sliders for the motor angles, a Meshcat viewer drawing the robot as the
// service computes it, live readouts. Everything comes from the API of the server that
// served this page (no other host is ever contacted). Angles are shown in degrees and sent
// in radians; each slider's range is the workspace's slice through the other angles
// (POST /v1/limits), so that no slider can leave the workspace (B-D: the forearm motor's
// range moves with theta2).
"use strict";
(() => {
  const INITIAL_HOST_DEG = [0, 10, 40, 0];
  const STEP_DEG = 0.01;
  const NAMES = ["theta1 (base yaw)", "theta2 (big arm)", "theta3 (forearm)", "theta4 (gripper)"];
  const VIEW_PATHS = ["/meshcat", "/Grid", "/Axes"];  // the camera target emulation of cmrobot.viz
  const $ = (id) => document.getElementById(id);
  const toRad = (deg) => (deg * Math.PI) / 180;
  const toDeg = (rad) => (rad * 180) / Math.PI;

  const viewer = new MeshCat.Viewer($("viewer"));
  const state = {
    configs: {}, config: null, hostRad: INITIAL_HOST_DEG.map(toRad),
    updating: false, dirty: false, modesBusy: false, modesDirty: false, drawing: false, animating: false,
  };

  async function api(path, body) {
    const init = body === undefined ? {} : {
      method: "POST", headers: {"content-type": "application/json"}, body: JSON.stringify(body),
    };
    const response = await fetch(path, init);
    const doc = await response.json();
    if (!response.ok) throw new Error(doc.error ? doc.error.message : `${response.status} ${response.statusText}`);
    return doc;
  }

  function apply(commands, keepView) {
    for (const command of commands) {
      if (keepView && (command.path.startsWith("/Cameras") || VIEW_PATHS.includes(command.path))) continue;
      viewer.handle_command(command);
    }
  }

  // -- the camera: the whole robot in view, whatever the pane's shape ------------------------
  // The scene is translated so that the robot's centre is at the origin, where the orbit
  // controls look (cmrobot.viz's camera-target emulation); the service places the camera in a
  // direction and at a distance made for the joints only. Here the distance along that
  // direction is set so that the 8 corners of the bounding box of everything drawn under
  // /meshcat (the bodies' shapes, not only their joints) lie inside both the vertical and the
  // horizontal field of view of the pane, with FIT_MARGIN to spare.
  const FIT_MARGIN = 1.06;
  function fitDistance() {
    const THREE = MeshCat.THREE;
    const node = viewer.scene_tree.find(["meshcat"]).object;
    node.updateMatrixWorld(true);
    const box = new THREE.Box3().setFromObject(node);
    if (box.isEmpty()) return null;
    const camera = viewer.camera;
    viewer.controls.update();  // the camera looks at the origin
    camera.updateMatrixWorld(true);
    const eye = new THREE.Vector3().setFromMatrixPosition(camera.matrixWorld);
    if (eye.lengthSq() === 0) return null;
    const back = eye.clone().normalize();  // from the origin towards the camera
    const right = new THREE.Vector3().setFromMatrixColumn(camera.matrixWorld, 0);
    const up = new THREE.Vector3().setFromMatrixColumn(camera.matrixWorld, 1);
    const tanV = Math.tan(toRad(camera.fov) / 2);
    const tanH = tanV * camera.aspect;
    let distance = 0;
    for (const x of [box.min.x, box.max.x]) for (const y of [box.min.y, box.max.y]) for (const z of [box.min.z, box.max.z]) {
      const corner = new THREE.Vector3(x, y, z);
      // a corner at depth (d - corner.back) is inside when |corner.right| <= tanH (d - corner.back), same for up
      const need = corner.dot(back) + FIT_MARGIN * Math.max(Math.abs(corner.dot(right)) / tanH, Math.abs(corner.dot(up)) / tanV);
      distance = Math.max(distance, need);
    }
    return distance;
  }

  // outwardOnly: move back if the robot grew out of view (a slider moved), never closer
  function fitCamera(outwardOnly) {
    const distance = fitDistance();
    const position = viewer.camera.position;  // in the camera's parent frame: a rotation about the origin
    const current = position.length();
    if (distance === null || current === 0 || (outwardOnly && current >= distance)) return;
    position.multiplyScalar(distance / current);
    viewer.camera.far = Math.max(viewer.camera.far, 4 * distance);
    viewer.camera.updateProjectionMatrix();
    viewer.controls.update();
    viewer.set_dirty();
    document.body.dataset.cameraDistance = distance.toFixed(4);
  }
  window.addEventListener("resize", () => fitCamera(false));  // after meshcat's own resize (registered first)

  function refresh() {
    const busy = state.updating || state.dirty || state.modesBusy || state.modesDirty || state.drawing;
    document.body.dataset.state = busy ? "busy" : "idle";
  }

  function status(text, isError) {
    $("status").textContent = text;
    $("status").classList.toggle("error", Boolean(isError));
  }

  // -- sliders -----------------------------------------------------------------------------
  function sliderTheta() { return [0, 1, 2, 3].map((i) => toRad($(`theta${i + 1}`).valueAsNumber)); }

  function labelSlider(i) {
    const value = $(`theta${i + 1}`).valueAsNumber;
    $(`theta${i + 1}-value`).textContent = `${value.toFixed(2)}° (${toRad(value).toFixed(4)} rad)`;
  }

  function setRange(i, lowerRad, upperRad) {
    const slider = $(`theta${i + 1}`);
    // rounded inwards to the 0.01 deg grid, so that every value the slider can take is inside;
    // a limit on the grid stays (1e-9 of a step = 2e-13 rad, within the workspace's 1e-12 rad)
    const lower = Math.ceil(toDeg(lowerRad) / STEP_DEG - 1e-9) * STEP_DEG;
    const upper = Math.floor(toDeg(upperRad) / STEP_DEG + 1e-9) * STEP_DEG;
    slider.min = lower.toFixed(2);
    slider.max = upper.toFixed(2);
    $(`theta${i + 1}-range`).innerHTML = `<span>${lower.toFixed(2)}°</span><span>${upper.toFixed(2)}°</span>`;
    labelSlider(i);
  }

  function buildSliders(config, thetaRad) {
    const box = state.configs[config];
    const holder = $("sliders");
    holder.innerHTML = "";
    for (let i = 0; i < 4; i++) {
      const div = document.createElement("div");
      div.className = "slider";
      div.innerHTML = `<label for="theta${i + 1}">${NAMES[i]}<span id="theta${i + 1}-value"></span></label>` +
        `<input type="range" id="theta${i + 1}" step="${STEP_DEG}">` +
        `<div class="range" id="theta${i + 1}-range"></div>`;
      holder.appendChild(div);
      const slider = $(`theta${i + 1}`);
      setRange(i, box.motor_box_lower_rad[i], box.motor_box_upper_rad[i]);
      slider.value = toDeg(thetaRad[i]).toFixed(2);
      labelSlider(i);
      slider.addEventListener("input", () => { labelSlider(i); moved(); });
    }
  }

  // -- the computations ----------------------------------------------------------------------
  function body(extra) { return {config: state.config, theta_rad: sliderTheta(), ...extra}; }

  async function update() {
    if (state.updating) { state.dirty = true; refresh(); return; }
    state.updating = true; state.dirty = false; refresh();
    const request = body();
    try {
      const [limits, pose, inertia, scene] = await Promise.all([
        api("/v1/limits", request), api("/v1/pose", request), api("/v1/inertia", request),
        state.animating ? null : api("/v1/scene", {...request, objects: false}),
      ]);
      if (scene !== null && pose.config === state.config) { apply(scene.commands, true); fitCamera(true); }
      limits.lower_rad.forEach((lower, i) => setRange(i, lower, limits.upper_rad[i]));
      state.hostRad = limits.host_theta_rad;
      const a13 = pose.points.A13;
      ["x", "y", "z"].forEach((axis, k) => { $(`a13-${axis}`).textContent = a13[k].toFixed(4); });
      $("jx").textContent = inertia.Jx_kgm2.toFixed(3);
      $("jz").textContent = inertia.Jz_kgm2.toFixed(3);
      $("host-note").textContent = `host angles (configuration A): ${limits.host_theta_rad.map((r) => toDeg(r).toFixed(2)).join(", ")}°; ` +
        `closure residual ${pose.closure_residual_m.toExponential(1)} m`;
      status(state.animating ? $("status").textContent : "ready");
      updateModes();
    } catch (error) {
      status(error.message, true);
    } finally {
      state.updating = false;
      if (state.dirty) update();
      refresh();
    }
  }

  async function updateModes() {
    if (state.modesBusy) { state.modesDirty = true; refresh(); return; }
    state.modesBusy = true; state.modesDirty = false; refresh();
    try {
      const modes = await api("/v1/modes", body({n_modes: 6}));
      const hz = (f) => (f === null ? "none" : f.toFixed(2));
      $("f-lateral").textContent = hz(modes.first_lateral_hz);
      $("f-inplane").textContent = hz(modes.first_in_plane_hz);
      const select = $("mode");
      const chosen = select.value || "1";
      select.innerHTML = modes.frequencies_hz.map((f, k) => `<option value="${k + 1}">${k + 1}: ${f.toFixed(1)} Hz</option>`).join("");
      select.value = chosen;
    } catch (error) {
      status(error.message, true);
    } finally {
      state.modesBusy = false;
      if (state.modesDirty) updateModes();
      refresh();
    }
  }

  async function drawScene(keepView) {
    state.drawing = true; refresh();
    try {
      const scene = await api("/v1/scene", body({objects: true}));
      viewer.handle_command({type: "delete", path: "/meshcat/cmrobot_beam"});
      apply(scene.commands, keepView);
      fitCamera(keepView);
    } finally {
      state.drawing = false; refresh();
    }
  }

  async function stopAnimation() {
    if (!state.animating) return;
    state.animating = false;
    viewer.animator.clear();
    $("stop").disabled = true;
    status("ready");
    await drawScene(true);
  }

  function moved() {
    if (state.animating) stopAnimation().then(update); else update();
  }

  async function selectConfig(name) {
    state.animating = false;
    viewer.animator.clear();
    $("stop").disabled = true;
    state.config = name;
    const hostMap = state.configs[name].host_map;
    buildSliders(name, hostMap.map((row) => row.reduce((sum, c, j) => sum + c * state.hostRad[j], 0)));
    try {
      await drawScene(false);
      await update();
    } catch (error) {
      status(error.message, true);
    }
  }

  async function animate() {
    const mode = Number($("mode").value || "1");
    status(`computing mode ${mode}...`);
    state.drawing = true; refresh();
    try {
      const doc = await api("/v1/scene/mode", body({mode}));
      apply(doc.commands, true);
      state.animating = true;
      $("stop").disabled = false;
      status(`mode ${doc.mode}: ${doc.frequency_hz.toFixed(2)} Hz (deflection magnified); Stop or move a slider to end`);
    } catch (error) {
      status(error.message, true);
    } finally {
      state.drawing = false; refresh();
    }
  }

  // -- a move: POST /v1/move, its torque and residual plots, played in the viewer ------------
  const PLOT_COLOURS = ["#1f77b4", "#d62728", "#2ca02c", "#9467bd"];
  const MOVE_FRAMES = 60;  // poses of the move made keys of the animation (the viewer interpolates between them)

  // a small line plot on a canvas: series = [{x: [...], y: [...], colour}], hlines = [y, ...] dashed
  function plot(canvas, series, {title, hlines = []}) {
    const ctx = canvas.getContext("2d");
    const w = canvas.width, h = canvas.height, left = 46, right = 8, top = 16, bottom = 18;
    ctx.clearRect(0, 0, w, h);
    const xs = series.flatMap((s) => s.x), ys = series.flatMap((s) => s.y).concat(hlines);
    const x0 = Math.min(...xs), x1 = Math.max(...xs);
    let y0 = Math.min(...ys), y1 = Math.max(...ys);
    if (y1 - y0 < 1e-12) { y0 -= 1; y1 += 1; }
    const px = (x) => left + ((x - x0) / (x1 - x0 || 1)) * (w - left - right);
    const py = (y) => top + (1 - (y - y0) / (y1 - y0)) * (h - top - bottom);
    ctx.font = "10px sans-serif"; ctx.fillStyle = "#333"; ctx.strokeStyle = "#999"; ctx.lineWidth = 1;
    ctx.strokeRect(left, top, w - left - right, h - top - bottom);
    ctx.fillText(title, left, 11);
    ctx.fillText(y1.toPrecision(3), 2, top + 8); ctx.fillText(y0.toPrecision(3), 2, h - bottom);
    ctx.fillText(`${x0.toFixed(2)} s`, left, h - 4); ctx.fillText(`${x1.toFixed(2)} s`, w - right - 40, h - 4);
    ctx.setLineDash([4, 3]);
    for (const y of hlines) { ctx.beginPath(); ctx.moveTo(left, py(y)); ctx.lineTo(w - right, py(y)); ctx.stroke(); }
    ctx.setLineDash([]);
    let points = 0;
    for (const s of series) {
      ctx.strokeStyle = s.colour; ctx.beginPath();
      s.x.forEach((x, k) => { if (k === 0) ctx.moveTo(px(x), py(s.y[k])); else ctx.lineTo(px(x), py(s.y[k])); });
      ctx.stroke();
      points += s.x.length;
    }
    canvas.dataset.points = String(points);
  }

  // unshaped: the same move without the shaper (its residual drawn grey under the shaped one's)
  function plotMove(doc, unshaped) {
    const torques = [0, 1, 2, 3].map((j) => ({x: doc.t_s, y: doc.torque_nm.map((row) => row[j]), colour: PLOT_COLOURS[j]}));
    plot($("torque-plot"), torques, {title: "joint torques M1-M4 [N m] (blue, red, green, purple)"});
    if (doc.residual) {
      const size = (d) => d.a13_deflection_m.map((v) => 1e3 * Math.hypot(v[0], v[1], v[2]));
      const tol = 1e3 * doc.residual.tolerance_m;
      const series = [{x: doc.deflection_t_s, y: size(doc), colour: "#cc1ad9"}];
      if (unshaped && unshaped.residual) series.unshift({x: unshaped.deflection_t_s, y: size(unshaped), colour: "#aaaaaa"});
      plot($("residual-plot"), series, {
        title: `A13 elastic deflection |d| [mm], tolerance dashed${unshaped ? "; unshaped grey" : ""}`, hlines: [tol],
      });
    }
  }

  // -- the input shaper of a move: its request block and the comparison with the unshaped move --
  const SHAPER_NAMES = {zv: "ZV", zvd: "ZVD", ei: "EI"};

  // the number typed, or "auto" (null); no range check here: the service names what is allowed
  function typedNumber(id, what, example) {
    const text = $(id).value.trim();
    if (text === "" || text.toLowerCase() === "auto") return null;
    const value = Number(text);
    if (!Number.isFinite(value)) throw new Error(`the ${what} "${text}" must be a number${example}`);
    return value;
  }

  // the shaper block of POST /v1/move, or null; auto frequency: the end pose's first in-plane mode
  async function shaperBody(to, payload) {
    const kind = $("move-shaper").value;
    if (kind === "none") return null;
    let hz = typedNumber("move-shaper-hz", "shaper frequency [Hz]", " or auto");
    if (hz === null) {
      const modes = await api("/v1/modes", {config: state.config, theta_rad: to, payload, n_modes: 6});
      if (modes.first_in_plane_hz === null) throw new Error("the end pose has no in-plane mode among its first 6: type the shaper frequency [Hz]");
      hz = modes.first_in_plane_hz;
    }
    const zeta = typedNumber("move-shaper-zeta", "shaper damping ratio", " or empty (the Rayleigh damping)");
    return {kind, frequencies_hz: [hz], ...(zeta === null ? {} : {damping_ratios: [zeta]})};
  }

  // the limits re-check of the shaped move: its highest use of a drive limit (NaN: not checked)
  function highestUse(peaks) {
    const checks = [["shaft_speed_rad_s", "max_speed_rad_s", "speed"], ["joint_accel_rad_s2", "max_accel_rad_s2", "acceleration"],
      ["joint_jerk_rad_s3", "max_jerk_rad_s3", "jerk"], ["shaft_torque_nm", "peak_torque_nm", "torque"]];
    let best = {share: -1, text: "-"};
    for (const [motor, row] of Object.entries(peaks)) {
      for (const [value, limit, what] of checks) {
        const share = row[value] / row[limit];
        if (Number.isFinite(share) && share > best.share) best = {share, text: `${motor} ${what} at ${(100 * share).toFixed(0)} % of its limit`};
      }
    }
    return best.text;
  }

  function showShaping(shaped, unshaped) {
    const s = shaped.shaping;
    const designs = s.shaper.designs.map((d) => `${d.kind} at ${d.frequency_hz.toFixed(2)} Hz, ζ = ${d.damping_ratio.toFixed(4)}`).join(" * ");
    $("move-shaping").innerHTML = `${designs}: delay <span id="move-delay">${s.delay_s.toFixed(4)}</span> s` +
      (s.stretch > 1 ? `, slowed ×${s.stretch.toFixed(3)}` : "") + `; limits re-checked on the shaped move: within (${highestUse(s.peaks)})`;
    const peak = (d) => (d.residual ? (1e3 * d.residual.peak_m).toFixed(4) : "-");
    const settle = (d) => (!d.residual ? "-" : d.residual.settle_s === null ? "not within the record" : d.residual.settle_s.toFixed(3));
    const row = (name, cls, f) => `<tr><th>${name}</th><td class="${cls} unshaped">${f(unshaped)}</td><td class="${cls} shaped">${f(shaped)}</td></tr>`;
    $("move-compare").innerHTML = `<tr><th></th><th>unshaped</th><th>${SHAPER_NAMES[$("move-shaper").value]}</th></tr>` +
      row("move [s]", "duration", (d) => d.duration_s.toFixed(3)) + row("residual peak [mm]", "peak", peak) +
      row("settles after the move in [s]", "settle", settle);
  }

  function clearShaping() {
    for (const id of ["move-error", "move-shaping", "move-compare"]) $(id).innerHTML = "";
  }

  function targetHostRad() {
    const values = $("move-to").value.split(",").map((v) => Number(v.trim()));
    if (values.length !== 4 || values.some((v) => !Number.isFinite(v))) {
      throw new Error(`the target "${$("move-to").value}" must be four host angles in degrees, e.g. 45,25,55,20`);
    }
    return values.map(toRad);
  }

  // the move's poses as keys of a Meshcat animation (meshcat's Animation, set_animation), played
  // once in real time by the viewer's own animator; then the animator is cleared, so that the
  // drawn robot answers the sliders again
  async function playMove(doc) {
    const n = doc.t_s.length;
    const picks = [...new Set(Array.from({length: MOVE_FRAMES}, (_, k) => Math.round((k * (n - 1)) / (MOVE_FRAMES - 1))))];
    const anim = await api("/v1/scene/move", {
      config: doc.config, t_s: picks.map((k) => doc.t_s[k]), theta_rad: picks.map((k) => doc.theta_rad[k]),
    });
    viewer.animator.clear();
    apply(anim.commands, true);
    const tracks = anim.commands.filter((c) => c.type === "set_animation").reduce((sum, c) => sum + c.animations.length, 0);
    document.body.dataset.moveTracks = String(tracks);
    document.body.dataset.moveKeys = String(picks.length);
    document.body.dataset.moveActions = String(viewer.animator.actions.length);  // the clips the viewer's animator plays
    document.body.dataset.move = "playing";
    await new Promise((resolve) => setTimeout(resolve, 1000 * anim.duration_s + 100));
    viewer.animator.clear();
  }

  async function runMove() {
    const button = $("move-run");
    button.disabled = true;
    document.body.dataset.move = "computing";
    state.drawing = true; refresh();
    try {
      if (state.animating) await stopAnimation();
      const hostMap = state.configs[state.config].host_map;
      const to = hostMap.map((row) => row.reduce((sum, c, j) => sum + c * targetHostRad()[j], 0));
      const kg = Number($("move-kg").value);
      const payload = kg > 0 ? {mass_kg: kg} : null;
      clearShaping();
      const request = {config: state.config, from_theta_rad: sliderTheta(), to_theta_rad: to, rate_hz: 200, payload};
      const shaper = await shaperBody(to, payload);
      const [doc, unshaped] = await Promise.all([
        api("/v1/move", shaper === null ? request : {...request, shaper}), shaper === null ? null : api("/v1/move", request),
      ]);
      plotMove(doc, unshaped);
      if (shaper !== null) showShaping(doc, unshaped);
      const peaks = Object.entries(doc.motors).map(([name, m]) => `${name} ${m.joint_peak_torque_nm.toFixed(0)}`).join(", ");
      const r = doc.residual;
      $("move-summary").textContent = `${doc.duration_s.toFixed(3)} s; peak torques [N m] ${peaks}` +
        (r ? `; residual ${(1e3 * r.peak_m).toFixed(3)} mm, settles in ${r.settle_s === null ? "-" : r.settle_s.toFixed(2)} s` : "");
      await playMove(doc);
      const box = state.configs[state.config];  // the box first: the old slice's ranges would clip the end pose
      doc.to_theta_rad.forEach((v, i) => {
        setRange(i, box.motor_box_lower_rad[i], box.motor_box_upper_rad[i]);
        $(`theta${i + 1}`).value = toDeg(v).toFixed(2);
        labelSlider(i);
      });
      document.body.dataset.move = "done";
      status(`moved in ${doc.duration_s.toFixed(3)} s`);
      update();
    } catch (error) {
      document.body.dataset.move = "failed";
      $("move-error").textContent = error.message;
      status(error.message, true);
    } finally {
      button.disabled = false;
      state.drawing = false; refresh();
    }
  }

  // -- a pallet cycle: POST /v1/cycle, polled, cancellable; cycles per hour as a bar chart --
  const CYCLE_POLL_MS = 300;
  const cycle = {patterns: {}, job: null};

  function barChart(canvas, rows) {  // rows = [{label, with, without}]: cycles/h with and without the waits
    const ctx = canvas.getContext("2d");
    const w = canvas.width, h = canvas.height, left = 40, bottom = 18, top = 16;
    ctx.clearRect(0, 0, w, h);
    const top1 = Math.max(...rows.map((r) => r.without), 1);
    const slot = (w - left - 8) / rows.length, bar = slot * 0.35;
    ctx.font = "10px sans-serif"; ctx.fillStyle = "#333";
    ctx.fillText("boxes per hour: with the settle waits (blue), without (grey)", left, 11);
    ctx.fillText(top1.toFixed(0), 2, top + 8); ctx.fillText("0", 2, h - bottom);
    rows.forEach((r, k) => {
      const x = left + k * slot + 0.1 * slot;
      const height = (v) => (v / top1) * (h - top - bottom);
      ctx.fillStyle = "#1f77b4"; ctx.fillRect(x, h - bottom - height(r.with), bar, height(r.with));
      ctx.fillStyle = "#aaaaaa"; ctx.fillRect(x + bar, h - bottom - height(r.without), bar, height(r.without));
      ctx.fillStyle = "#333"; ctx.fillText(r.label, x + bar / 2, h - 4);
    });
    canvas.dataset.bars = String(rows.length);
  }

  function showCycle(result) {
    const rows = Object.entries(result.configs).map(([name, c]) => ({
      label: name, with: c.cycles_per_hour, without: c.cycles_per_hour_without_waits, c,
    }));
    barChart($("cycle-plot"), rows);
    $("cycle-table").innerHTML = "<tr><th>config</th><th>boxes/h</th><th>no waits</th><th>mean wait [s]</th><th>ratings</th></tr>" +
      rows.map((r) => `<tr data-config="${r.label}"><td>${r.label}</td><td class="cph">${r.with.toFixed(0)}</td>` +
        `<td>${r.without.toFixed(0)}</td><td>${r.c.mean_wait_s.toFixed(3)}</td><td>${r.c.within_ratings ? "within" : "NO"}</td></tr>`).join("");
  }

  function cyclePattern() {
    const size = $("cycle-size").value.split(",").map((v) => Number(v.trim()));
    if (size.length !== 3 || size.some((v) => !Number.isInteger(v) || v < 1)) {
      throw new Error(`rows x columns x layers "${$("cycle-size").value}" must be three whole numbers >= 1, e.g. 1,2,1`);
    }
    const base = cycle.patterns[$("cycle-pattern").value];
    return {...base, rows: size[0], columns: size[1], layers: size[2]};
  }

  async function runCycle() {
    const run = $("cycle-run"), cancel = $("cycle-cancel");
    try {
      const configs = $("cycle-configs").value.split(",").map((v) => v.trim().toUpperCase()).filter(Boolean);
      const kg = Number($("cycle-kg").value);
      const submitted = await api("/v1/cycle", {config: configs, pattern: cyclePattern(), payload_kg: kg > 0 ? kg : null});
      cycle.job = submitted.id;
      document.body.dataset.cycleProgress = "0";
      $("cycle-progress").value = 0;
      run.disabled = true; cancel.disabled = false;
      document.body.dataset.cycle = "running";
      $("cycle-state").textContent = `job ${submitted.id}: queued`;
      for (;;) {
        const job = await api(`/v1/jobs/${submitted.id}`);
        $("cycle-progress").value = job.progress;
        $("cycle-state").textContent = `job ${job.id}: ${job.state}, ${(100 * job.progress).toFixed(0)} %`;
        document.body.dataset.cycleProgress = String(job.progress);
        if (job.state === "done") { showCycle(job.result); document.body.dataset.cycle = "done"; break; }
        if (["cancelled", "failed"].includes(job.state)) {
          document.body.dataset.cycle = job.state;
          if (job.message) $("cycle-state").textContent += `: ${job.message}`;
          break;
        }
        await new Promise((resolve) => setTimeout(resolve, CYCLE_POLL_MS));
      }
    } catch (error) {
      document.body.dataset.cycle = "failed";
      $("cycle-state").textContent = error.message;
    } finally {
      cycle.job = null;
      run.disabled = false; cancel.disabled = true;
    }
  }

  async function cancelCycle() {
    if (cycle.job === null) return;
    try { await api(`/v1/jobs/${cycle.job}/cancel`, {}); } catch (error) { $("cycle-state").textContent = error.message; }
  }

  async function startCycles() {
    for (const shipped of await api("/v1/patterns")) cycle.patterns[shipped.key] = shipped.pattern;
    $("cycle-pattern").innerHTML = Object.entries(cycle.patterns).map(([key, p]) => `<option value="${key}">${p.name || key}</option>`).join("");
    $("cycle-run").addEventListener("click", runCycle);
    $("cycle-cancel").addEventListener("click", cancelCycle);
  }

  async function start() {
    try {
      for (const config of await api("/v1/configurations")) state.configs[config.name] = config;
      const select = $("config");
      select.innerHTML = Object.keys(state.configs).map((name) => `<option>${name}</option>`).join("");
      select.value = "D";
      select.addEventListener("change", () => selectConfig(select.value));
      $("animate").addEventListener("click", animate);
      $("stop").addEventListener("click", stopAnimation);
      $("move-run").addEventListener("click", runMove);
      await startCycles();
      await selectConfig("D");
    } catch (error) {
      status(error.message, true);
    }
  }

  start();
})();
