(function () {
  "use strict";
  const data = JSON.parse(document.getElementById("rig-data").textContent);
  const place = (host, svg, attrs) => {
    const div = document.createElement("div");
    div.className = "plot";
    for (const [k, v] of Object.entries(attrs)) div.dataset[k] = String(v);
    div.append(svg);
    host.append(div);
  };
  for (const c of data.captures || []) {
    const host = document.getElementById("capture-plots-" + c.index);
    if (!host || c.t.length === 0) continue;
    const tmax = c.t[c.t.length - 1];
    for (const [axis, key, sdKey] of [["roll", "roll", "roll"], ["pitch", "pitch", "pitch"],
                                      ["heading", "heading", "yaw"]]) {
      const points = c.t.map((t, i) => ({t, v: c[key][i]}));
      const mean = c.mean[axis], sd = c.std[sdKey];
      const marks = [];
      if (mean !== null && sd !== null)
        marks.push(Plot.rect([{x1: 0, x2: tmax, y1: mean - sd, y2: mean + sd}],
                             {x1: "x1", x2: "x2", y1: "y1", y2: "y2", fill: "#9ecae1",
                              fillOpacity: 0.45}));
      if (mean !== null) marks.push(Plot.ruleY([mean], {stroke: "#d62728", strokeWidth: 1.2}));
      marks.push(Plot.line(points, {x: "t", y: "v", stroke: "#1f4e9c", strokeWidth: 0.8}));
      const svg = Plot.plot({
        width: 680, height: 118, marginLeft: 78, marginTop: 14, marginBottom: 30,
        style: {fontSize: "9px"},
        x: {label: "time since the first sample (s)", domain: [0, tmax]},
        y: {label: axis + " (deg)", grid: true, ticks: 4, tickFormat: ".4f"},
        marks
      });
      place(host, svg, {kind: "capture", capture: c.name, axis, points: c.t.length});
    }
  }
  const errorBars = (rows, opts) => [
    Plot.ruleX(rows, {x: "label", y1: "lo", y2: "hi", stroke: "#333"}),
    Plot.tickY(rows, {x: "label", y: "lo", stroke: "#333"}),
    Plot.tickY(rows, {x: "label", y: "hi", stroke: "#333"}),
    Plot.dot(rows, {x: "label", y: "value", fill: opts.fill, r: 3.5, stroke: "white"})
  ];
  for (const axis of ["roll", "pitch", "yaw"]) {
    const host = document.getElementById("method-plot-" + axis);
    const rows = (data.methods || []).filter((m) => m.axis === axis);
    if (!host || rows.length === 0) continue;
    const svg = Plot.plot({
      width: 220, height: 220, marginLeft: 62, marginBottom: 44, style: {fontSize: "9px"},
      x: {type: "band", padding: 0.5, label: null, tickRotate: -30},
      y: {label: axis + " misalignment (deg)", grid: true, ticks: 5, tickFormat: ".3f"},
      marks: errorBars(rows, {fill: "#1f4e9c"})
    });
    place(host, svg, {kind: "methods", axis, points: rows.length});
  }
  for (const axis of ["roll", "pitch", "yaw"]) {
    const host = document.getElementById("verify-plot-" + axis);
    const rows = (data.verify || []).filter((v) => v.axis === axis);
    if (!host || rows.length === 0) continue;
    const svg = Plot.plot({
      width: 220, height: 220, marginLeft: 62, marginBottom: 44, style: {fontSize: "9px"},
      x: {type: "band", padding: 0.35, label: null, tickRotate: -30},
      y: {label: axis + " residual (deg)", grid: true, ticks: 5, tickFormat: ".3f"},
      marks: [
        Plot.barY(rows, {x: "label", y1: "tlo", y2: "thi", fill: "#c7e9c0"}),
        Plot.ruleY([0], {stroke: "#888"}),
        ...errorBars(rows, {fill: "#d62728"})
      ]
    });
    place(host, svg, {kind: "verify", axis, points: rows.length});
  }
  // The drift page: per axis, each calibration's as-found (its result +- U) and as-left (the set
  // it left, +- the U of the result written, drawn beside it), the drift bound about the
  // previous as-left (shaded), flagged calibrations ringed in red.
  for (const axis of ["roll", "pitch", "yaw"]) {
    const host = document.getElementById("drift-plot-" + axis);
    const rows = (data.drift || []).filter((d) => d.axis === axis)
                                   .map((d) => Object.assign({date: new Date(d.started)}, d));
    if (!host || rows.length === 0) continue;
    const found = rows.filter((d) => d.found !== null);
    const left = rows.filter((d) => d.left !== null);
    const bound = rows.filter((d) => d.blo !== null);
    const flagged = found.filter((d) => d.flagged);
    const svg = Plot.plot({
      width: 680, height: 210, marginLeft: 78, marginRight: 20, marginTop: 14, marginBottom: 30,
      style: {fontSize: "9px"},
      x: {type: "utc", label: "date of the calibration (UTC)", inset: 20},
      y: {label: axis + " misalignment (deg)", grid: true, ticks: 5, tickFormat: ".4f"},
      marks: [
        Plot.ruleX(bound, {x: "date", y1: "blo", y2: "bhi", stroke: "#9ecae1", strokeWidth: 12,
                           strokeOpacity: 0.7, className: "drift-bound"}),
        Plot.line(left, {x: "date", y: "left", curve: "step-after", stroke: "#2ca02c",
                         strokeDasharray: "3,2", dx: 5}),
        Plot.ruleX(left, {x: "date", y1: "llo", y2: "lhi", stroke: "#2ca02c", dx: 5}),
        Plot.dot(left, {x: "date", y: "left", fill: "#2ca02c", r: 3, dx: 5, className: "as-left"}),
        Plot.ruleX(found, {x: "date", y1: "lo", y2: "hi", stroke: "#333"}),
        Plot.dot(found, {x: "date", y: "found", fill: "#1f4e9c", r: 3.5, stroke: "white",
                         className: "as-found"}),
        Plot.dot(flagged, {x: "date", y: "found", r: 8, stroke: "#d62728", strokeWidth: 1.5,
                           fill: "none", className: "flagged"})
      ]
    });
    place(host, svg, {kind: "drift", axis, points: found.length, left: left.length,
                      flagged: flagged.length});
  }
  // The drift page: per parameter of the sensors' own errors, each session's estimate +- U over
  // time, coloured by the estimate's name, an estimate beyond its tolerance ringed in red.
  const imuHost = document.getElementById("imu-plots");
  const imuRows = new Map();
  for (const p of data.imu || []) {
    if (!imuRows.has(p.parameter)) imuRows.set(p.parameter, []);
    imuRows.get(p.parameter).push(Object.assign({date: new Date(p.started)}, p));
  }
  // One colour per estimate on every plot, its legend on the first.
  const estimates = [...new Set((data.imu || []).map((d) => d.estimate))];
  for (const [parameter, rows] of imuHost ? imuRows : []) {
    const failed = rows.filter((d) => d.pass === false);
    const svg = Plot.plot({
      width: 340, height: 170, marginLeft: 70, marginRight: 12, marginTop: 14, marginBottom: 30,
      style: {fontSize: "9px"},
      x: {type: "utc", label: null, inset: 20, ticks: 3},
      y: {label: parameter + " (" + rows[0].unit + ")", grid: true, ticks: 4, nice: true,
          inset: 6},
      color: {type: "categorical", domain: estimates, legend: estimates.length > 1 &&
                                                          imuHost.childElementCount === 0},
      marks: [
        Plot.ruleX(rows, {x: "date", y1: "lo", y2: "hi", stroke: "#333"}),
        Plot.dot(rows, {x: "date", y: "value", fill: "estimate", r: 3.5, stroke: "white",
                        className: "imu-estimate"}),
        Plot.dot(failed, {x: "date", y: "value", r: 8, stroke: "#d62728", strokeWidth: 1.5,
                          fill: "none", className: "flagged"})
      ]
    });
    const host = document.createElement("div");
    host.id = "imu-plot-" + parameter;
    host.className = "imu-plot";
    imuHost.append(host);
    place(host, svg, {kind: "imu", parameter, points: rows.length, failed: failed.length});
  }
  // cert.html#only=method-plot-yaw shows that element alone (for a picture of one plot:
  // chromium --headless --screenshot=plot.png 'file:///.../cert.html#only=capture-plots-0').
  const only = location.hash.startsWith("#only=") &&
               document.getElementById(decodeURIComponent(location.hash.slice(6)));
  if (only) document.body.replaceChildren(only);
  document.body.dataset.plotted = "true";
})();
