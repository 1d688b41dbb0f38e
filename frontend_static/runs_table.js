// The runs list: newest first, filtered, paged, polled for live status and progress.
// Rows are keyed by run id and updated in place, so links stay clickable while polling.
// Runs ticked in the first column open together in the 3D viewer (/viewer?run=A&run=B).

import { api, el, showMessage } from "./api.js";

const PAGE = 20;
const ACTIVE = new Set(["queued", "running"]);
// A run's downloads, by the names of its links (docs/api.md#exports).
const EXPORTS = [["CSV", "csv"], ["NPZ", "npz"], ["MJCF", "mjcf"]];

// The viewer showing ``ids`` together: the first as the tab's run, the others compared with it.
export function viewerUrl(ids) {
  return "/viewer?" + ids.map((id) => `run=${encodeURIComponent(id)}`).join("&");
}

function num(v, digits = 4) {
  return v === null || v === undefined ? "–" : (+v).toPrecision(digits).replace(/\.?0+$/, "");
}

// A field run's rows and the mode each was crossed in ("5 rows: pitch, roll, ..."); empty for
// the paper's one row.
export function rowsText(summary) {
  if (!summary || !(summary.rows > 1)) return "";
  const modes = (summary.row_modes || []).map((m) => m || "–");
  return `${summary.rows} rows` + (modes.length ? `: ${modes.join(", ")}` : "");
}

function when(iso) {
  if (!iso) return "";
  const d = new Date(iso);
  return isNaN(d) ? iso : d.toLocaleString();
}

export class RunsTable {
  constructor({ table, status, strategy, prev, next, count, message, compare }) {
    this.tbody = table.querySelector("tbody");
    this.selected = new Set();
    this.compareButton = compare;
    compare.addEventListener("click", () => {
      window.open(viewerUrl([...this.selected]), "_blank", "noopener");
    });
    this.filters = { status, strategy };
    this.countEl = count;
    this.message = message;
    this.offset = 0;
    this.rows = new Map();
    this.timer = null;
    this.inflight = false;
    prev.addEventListener("click", () => this.page(-PAGE));
    next.addEventListener("click", () => this.page(PAGE));
    this.prevButton = prev;
    this.nextButton = next;
    for (const f of [status, strategy]) f.addEventListener("change", () => this.page(-this.offset));
  }

  setStrategies(names) {
    for (const n of names) this.filters.strategy.append(el("option", { value: n, textContent: n }));
  }

  page(delta) {
    this.offset = Math.max(0, this.offset + delta);
    this.refresh();
  }

  start(periodMs = 1000) {
    this.refresh();
    this.timer = setInterval(() => this.refresh(), periodMs);
  }

  async refresh() {
    if (this.inflight) return;
    this.inflight = true;
    const q = new URLSearchParams({ limit: PAGE, offset: this.offset });
    if (this.filters.status.value) q.set("status", this.filters.status.value);
    if (this.filters.strategy.value) q.set("strategy", this.filters.strategy.value);
    try {
      const page = await api(`/api/runs?${q}`);
      this.render(page);
      showMessage(this.message, "");
    } catch (err) {
      showMessage(this.message, "error", err, "Could not list runs:");
    } finally {
      this.inflight = false;
    }
  }

  render(page) {
    const seen = new Set();
    let previous = null;
    for (const run of page.data) {
      seen.add(run.id);
      let row = this.rows.get(run.id);
      if (!row) {
        row = this.makeRow(run);
        this.rows.set(run.id, row);
      }
      this.update(row, run);
      const after = previous ? previous.tr.nextSibling : this.tbody.firstChild;
      if (row.tr !== after) this.tbody.insertBefore(row.tr, after);
      previous = row;
    }
    for (const [id, row] of this.rows) {
      if (!seen.has(id)) {
        row.tr.remove();
        this.rows.delete(id);
        this.selected.delete(id);
      }
    }
    this.showSelection();
    const last = Math.min(this.offset + page.data.length, page.count);
    this.countEl.textContent = page.count
      ? `${this.offset + 1}–${last} of ${page.count}`
      : "no runs yet: submit one above";
    this.prevButton.disabled = this.offset === 0;
    this.nextButton.disabled = last >= page.count;
  }

  makeRow(run) {
    const cells = {};
    const tr = el("tr", { dataset: { runId: run.id } });
    for (const name of ["select", "id", "strategy", "pace", "k", "rows", "status", "progress", "outcome", "energy", "created", "links"]) {
      cells[name] = el("td", { class: name });
      tr.append(cells[name]);
    }
    cells.id.append(el("code", { textContent: run.id }));
    const pick = el("input", { type: "checkbox", class: "compare-pick", title: "compare in 3D" });
    pick.addEventListener("change", () => {
      if (pick.checked) this.selected.add(run.id);
      else this.selected.delete(run.id);
      this.showSelection();
    });
    cells.select.append(pick);
    cells.energy.classList.add("num");
    const bar = el("progress", { max: 1, value: 0 });
    const barText = el("span", { class: "muted" });
    // why a running run stands still: it waits for (or builds) the planner cache
    const note = el("div", { class: "progress-note", hidden: true });
    cells.progress.append(bar, " ", barText, note);
    const view = el("a", {
      href: run.links.viewer,
      target: "_blank",
      rel: "noopener",
      textContent: "3D view",
      class: "view-link",
    });
    const json = el("a", {
      href: run.links.result,
      download: `beamsense-run-${run.id}.json`,
      textContent: "JSON",
      class: "json-link",
    });
    const cancel = el("button", { type: "button", class: "small secondary cancel", textContent: "cancel" });
    cancel.addEventListener("click", async () => {
      cancel.disabled = true;
      try {
        await api(run.links.cancel, { method: "POST" });
      } catch (err) {
        showMessage(this.message, "error", err, `Could not cancel ${run.id}:`);
      }
      this.refresh();
    });
    const exports = el("span", { class: "exports" });
    EXPORTS.forEach(([name, link], i) => {
      if (i) exports.append(" · ");
      exports.append(el("a", { href: run.links[link], textContent: name, class: `export-${name.toLowerCase()}` }));
    });
    cells.links.append(view, json, exports, cancel);
    return { tr, cells, bar, barText, note, json, exports, pick, cancel };
  }

  showSelection() {
    const n = this.selected.size;
    this.compareButton.disabled = n < 2;
    this.compareButton.textContent = n < 2 ? "compare selected in 3D" : `compare ${n} runs in 3D`;
  }

  update(row, run) {
    const c = row.cells;
    const summary = run.summary || {};
    c.strategy.textContent = run.strategy;
    c.pace.textContent = run.pace;
    c.k.textContent = summary.k1_hat == null ? "" : `${num(summary.k1_hat, 3)}, ${num(summary.k2_hat, 3)}`;
    c.rows.textContent = rowsText(summary);
    c.status.replaceChildren(el("span", { class: `status ${run.status}`, textContent: run.status }));
    row.tr.dataset.status = run.status;
    const active = ACTIVE.has(run.status);
    row.bar.value = active ? run.progress.fraction : 1;
    row.barText.textContent = active
      ? `${num(run.progress.sim_time_s, 3)} / ${num(run.progress.time_limit_s, 3)} s`
      : `${num(run.progress.sim_time_s, 3)} s simulated`;
    const note = active ? run.progress.message : null;
    row.note.textContent = note || "";
    row.note.hidden = !note;
    row.tr.dataset.phase = active ? run.progress.phase || "" : "";
    c.outcome.textContent = summary.outcome || (run.error ? `error: ${run.error}` : "");
    c.outcome.title = summary.reason || run.error || "";
    c.energy.textContent = summary.energy_mj === undefined ? "" : num(summary.energy_mj);
    c.created.textContent = when(run.created_at);
    row.json.hidden = run.status !== "succeeded";
    row.exports.hidden = run.status !== "succeeded";
    row.pick.disabled = run.status !== "succeeded";
    row.cancel.hidden = !active;
  }
}
