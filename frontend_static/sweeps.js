// Sweeps: submit a grid (over the run form's values), a named study or a list of configs; then
// follow the sweep's progress, its aggregate table and a plot of any column against another.

import uPlot from "./vendor/uplot/uPlot.esm.js";
import { ApiError, api, el, showMessage } from "./api.js";
import { viewerUrl } from "./runs_table.js";

const COMPARE_MAX = 4; // runs the sweep's "compare" link opens together
const POLL_MS = 1500; // the progress line
// The table of a large sweep costs the service far more to build than its progress: it is
// fetched again only when runs have ended or started, and at most every TABLE_MS_PER_RUN ms
// per run (6 s for 2000 runs, every poll for a few hundred), and once more at the end.
const TABLE_MS_PER_RUN = 3;

// Suggestions only: the service checks the name and lists the valid ones if it is unknown.
const STUDY_SUGGESTIONS = ["table1", "table2", "table3", "table4", "fig6", "fig8", "ksweep"];
const NUMERIC_HINT = ["energy_mj", "sim_time_s", "peak_contact_force_n", "final_x_m", "k1_hat", "k2_hat", "wall_s"];

// "40 s", "12 min", "3.5 h": an ETA's precision
function duration(s) {
  if (s < 90) return `${Math.max(1, Math.round(s))} s`;
  if (s < 90 * 60) return `${Math.round(s / 60)} min`;
  return `${(s / 3600).toFixed(1)} h`;
}

function parseValue(text) {
  const t = text.trim();
  if (t === "true" || t === "false") return t === "true";
  const n = Number(t);
  return t !== "" && Number.isFinite(n) ? n : t.replace(/^["']|["']$/g, "");
}

// "beams.k1 = 0.05, 0.2" lines -> {"beams.k1": [0.05, 0.2]}
export function parseGrid(text) {
  const grid = {};
  text.split("\n").forEach((line, i) => {
    if (!line.trim() || line.trim().startsWith("#")) return;
    const m = line.match(/^\s*([\w.]+)\s*[=:]\s*(.+)$/);
    if (!m) {
      throw new ApiError(0, [{ field: `grid line ${i + 1}`, message: `expected "path = v1, v2", got ${JSON.stringify(line)}` }]);
    }
    grid[m[1]] = m[2].split(",").map(parseValue);
  });
  return grid;
}

export class Sweeps {
  constructor({ form, runForm, message, view, onSubmitted }) {
    this.form = form;
    this.runForm = runForm;
    this.message = message;
    this.view = view;
    this.onSubmitted = onSubmitted;
    this.sweepId = null;
    this.timer = null;
    this.plot = null;
    this.data = null;
    this.tableAt = 0; // when this.data's table was fetched (ms)
    this.opened = 0; // counts open(): a refresh begun for an earlier one drops its answers
    this.busy = null; // the open() a refresh is under way for
    const list = document.getElementById("study-names");
    for (const name of STUDY_SUGGESTIONS) list.append(el("option", { value: name }));
    form.addEventListener("change", (e) => {
      if (e.target.name === "kind") this.showKind();
    });
    form.addEventListener("submit", (e) => {
      e.preventDefault();
      this.submit();
    });
    document.getElementById("sweep-open").addEventListener("click", () => {
      const id = document.getElementById("sweep-open-id").value.trim();
      if (id) this.open(id);
    });
    for (const id of ["sweep-x", "sweep-y"]) {
      const select = document.getElementById(id);
      select.addEventListener("change", () => {
        select.dataset.chosen = "true"; // the user's choice survives refreshes
        this.drawPlot();
      });
    }
    this.showKind();
  }

  kind() {
    return this.form.querySelector('input[name="kind"]:checked').value;
  }

  showKind() {
    const kind = this.kind();
    for (const k of ["grid", "study", "configs"]) this.form.querySelector(`.kind-${k}`).hidden = k !== kind;
  }

  body() {
    const kind = this.kind();
    const name = document.getElementById("sweep-name").value.trim();
    const body = name ? { name } : {};
    if (kind === "grid") {
      body.base = this.runForm.values();
      body.grid = parseGrid(document.getElementById("sweep-grid").value);
    } else if (kind === "study") {
      body.study = document.getElementById("sweep-study").value.trim();
    } else {
      try {
        body.configs = JSON.parse(document.getElementById("sweep-configs").value);
      } catch (err) {
        throw new ApiError(0, [{ field: "configs", message: `not valid JSON: ${err.message}` }]);
      }
    }
    return body;
  }

  async submit() {
    const button = document.getElementById("sweep-submit");
    button.disabled = true;
    try {
      const accepted = await api("/api/sweeps", { method: "POST", body: this.body() });
      showMessage(this.message, "ok", `Sweep ${accepted.id} accepted: ${accepted.n_runs} runs queued.`);
      this.runForm.clearErrors();
      this.open(accepted.id);
      if (this.onSubmitted) this.onSubmitted();
    } catch (err) {
      showMessage(this.message, "error", err, err.status ? undefined : "Please fix the sweep:");
      if (err instanceof ApiError && this.kind() === "grid") this.runForm.showErrors(err.items);
    } finally {
      button.disabled = false;
    }
  }

  open(id) {
    this.sweepId = id;
    this.opened += 1;
    this.data = null;
    this.tableAt = 0;
    document.getElementById("sweep-open-id").value = id;
    clearInterval(this.timer);
    this.refresh();
    this.timer = setInterval(() => this.refresh(), POLL_MS);
  }

  // The progress every poll; the table when it has changed (see TABLE_MS_PER_RUN).
  async refresh() {
    const id = this.sweepId;
    const opened = this.opened;
    if (!id || this.busy === opened) return;
    this.busy = opened;
    const stale = () => opened !== this.opened; // another sweep (or this one again) was opened
    const path = `/api/sweeps/${encodeURIComponent(id)}`;
    try {
      if (this.data) {
        const summary = await api(`${path}/progress`);
        if (stale()) return;
        this.renderSummary(summary);
        const finished = summary.progress.done >= summary.progress.total;
        const changed = JSON.stringify(summary.progress.counts) !== JSON.stringify(this.data.progress.counts);
        const due = Date.now() - this.tableAt >= TABLE_MS_PER_RUN * summary.n_runs;
        if (!changed && finished) clearInterval(this.timer); // the table shown is the final one
        if (!changed || !(due || finished)) return;
      }
      const sweep = await api(path);
      if (stale()) return;
      this.tableAt = Date.now();
      this.render(sweep);
      if (sweep.progress.done >= sweep.progress.total) clearInterval(this.timer);
    } catch (err) {
      if (stale()) return;
      clearInterval(this.timer);
      showMessage(this.message, "error", err, `Could not load sweep ${id}:`);
    } finally {
      if (this.busy === opened) this.busy = null;
    }
  }

  render(sweep) {
    this.data = sweep;
    this.renderSummary(sweep);
    this.renderTable(sweep);
    this.fillAxes(sweep);
    this.drawPlot();
  }

  // What the sweep is and how far it has got (its table's rows may be a poll or two older).
  renderSummary(sweep) {
    this.view.hidden = false;
    document.getElementById("sweep-title").textContent =
      `Sweep ${sweep.id}${sweep.name ? ` (${sweep.name})` : ""}: ${sweep.kind}, varied ${sweep.varied.join(", ") || "nothing"}`;
    const counts = Object.entries(sweep.progress.counts)
      .filter(([, n]) => n)
      .map(([s, n]) => `${n} ${s}`)
      .join(", ");
    const eta = sweep.progress.eta_s;
    document.getElementById("sweep-progress").textContent =
      `${sweep.progress.done} / ${sweep.progress.total} done (${counts})` +
      (eta === null || eta === undefined ? "" : `, about ${duration(eta)} left`);
    document.getElementById("sweep-csv").href = sweep.links.csv;
    const png = document.getElementById("sweep-png");
    png.hidden = !sweep.links.plot;
    if (sweep.links.plot) png.href = sweep.links.plot;
  }

  renderTable(sweep) {
    const table = document.getElementById("sweep-table");
    const head = el("tr", {}, ...sweep.columns.map((c) => el("th", { textContent: c })));
    const rows = sweep.table.map((row) =>
      el(
        "tr",
        {},
        ...sweep.columns.map((c) => {
          const v = row[c];
          if (c === "run_id") {
            return el("td", {}, el("a", { href: viewerUrl([v]), target: "_blank", rel: "noopener", textContent: v }));
          }
          const text = v === null || v === undefined ? "" : typeof v === "number" ? String(+v.toPrecision(5)) : String(v);
          return el("td", { class: typeof v === "number" ? "num" : "", textContent: text });
        }),
      ),
    );
    table.replaceChildren(el("thead", {}, head), el("tbody", {}, ...rows));
  }

  fillAxes(sweep) {
    const xs = document.getElementById("sweep-x");
    const ys = document.getElementById("sweep-y");
    const numeric = sweep.columns.filter((c) => c !== "index" && sweep.table.some((r) => typeof r[c] === "number"));
    const key = numeric.join("|");
    if (xs.dataset.key === key) return;
    const keepX = xs.dataset.chosen ? xs.value : null;
    const keepY = ys.dataset.chosen ? ys.value : null;
    xs.replaceChildren(...["index", ...numeric].map((c) => el("option", { value: c, textContent: c })));
    ys.replaceChildren(...numeric.map((c) => el("option", { value: c, textContent: c })));
    xs.dataset.key = key;
    const firstVaried = sweep.varied.find((c) => numeric.includes(c));
    xs.value = numeric.includes(keepX) || keepX === "index" ? keepX : firstVaried || "index";
    ys.value = numeric.includes(keepY) ? keepY : NUMERIC_HINT.find((c) => numeric.includes(c)) || numeric[0] || "";
  }

  drawPlot() {
    const host = document.getElementById("sweep-plot");
    const sweep = this.data;
    const xName = document.getElementById("sweep-x").value;
    const yName = document.getElementById("sweep-y").value;
    if (!sweep || !xName || !yName) return;
    const points = sweep.table
      .map((r) => [r[xName], r[yName], r.run_id])
      .filter(([x, y]) => typeof x === "number" && typeof y === "number")
      .sort((a, b) => a[0] - b[0]);
    const data = [points.map((p) => p[0]), points.map((p) => p[1])];
    this.pointRuns = points.map((p) => p[2]);
    const compare = document.getElementById("sweep-compare");
    const ids = this.pointRuns.filter(Boolean).slice(0, COMPARE_MAX);
    compare.hidden = ids.length < 2;
    compare.href = viewerUrl(ids);
    const opts = {
      width: Math.max(300, host.clientWidth || 420),
      height: 220,
      scales: {
        x: {
          time: false,
          range: (u, lo, hi) => {
            const pad = hi > lo ? 0.06 * (hi - lo) : Math.abs(lo) * 0.1 || 1;
            return [lo - pad, hi + pad];
          },
        },
      },
      axes: [{ label: xName }, { label: yName }],
      series: [
        { label: xName },
        { label: yName, stroke: "#1f6feb", paths: () => null, points: { show: true, size: 7, fill: "#1f6feb" } },
      ],
      legend: { show: false },
      hooks: { draw: [(u) => this.placeLinks(u)] },
    };
    if (this.plot && this.plot.__key === `${xName}|${yName}`) {
      this.plot.setData(data);
      return;
    }
    if (this.plot) this.plot.destroy();
    this.plot = new uPlot(opts, data, host);
    this.plot.__key = `${xName}|${yName}`;
  }

  // One link per plotted point, laid over it: clicking a point opens its run in the viewer.
  placeLinks(u) {
    const layer = u.over;
    for (const a of layer.querySelectorAll("a.plot-point")) a.remove();
    const [xs, ys] = [u.data[0], u.data[1]];
    xs.forEach((x, i) => {
      const runId = this.pointRuns[i];
      if (!runId) return;
      const a = el("a", {
        href: viewerUrl([runId]),
        target: "_blank",
        rel: "noopener",
        class: "plot-point",
        title: `run ${runId}: open in 3D`,
        dataset: { runId },
      });
      a.style.left = `${u.valToPos(x, "x")}px`;
      a.style.top = `${u.valToPos(ys[i], "y")}px`;
      layer.append(a);
    });
  }
}
