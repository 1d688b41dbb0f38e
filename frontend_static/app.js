// The beamsense page: submit runs and sweeps, follow them, open the 3D viewer, download results.
// Plain ES modules, no build step; uPlot is vendored under vendor/uplot.

import { api, getToken, setToken, showMessage } from "./api.js";
import { RunForm } from "./run_form.js";
import { RunsTable } from "./runs_table.js";
import { Sweeps } from "./sweeps.js";

const $ = (id) => document.getElementById(id);

async function main() {
  const token = $("api-token");
  token.value = getToken();
  token.addEventListener("change", () => setToken(token.value.trim()));

  const runs = new RunsTable({
    table: $("runs-table"),
    status: $("filter-status"),
    strategy: $("filter-strategy"),
    prev: $("runs-prev"),
    next: $("runs-next"),
    count: $("runs-count"),
    message: $("runs-message"),
    compare: $("runs-compare"),
  });
  runs.start(1000);

  const form = new RunForm($("run-fields"));
  const runMessage = $("run-message");
  try {
    await form.load();
    runs.setStrategies(form.strategies());
  } catch (err) {
    showMessage(runMessage, "error", err, "Could not load the run parameters from /openapi.json:");
  }

  $("run-reset").addEventListener("click", () => {
    form.reset();
    showMessage(runMessage, "");
  });
  $("run-form").addEventListener("submit", async (event) => {
    event.preventDefault();
    const button = $("run-submit");
    button.disabled = true;
    try {
      const accepted = await api("/api/runs", { method: "POST", body: form.values() });
      form.clearErrors();
      showMessage(runMessage, "ok", `Run ${accepted.id} accepted (${accepted.status}).`);
      runMessage.dataset.runId = accepted.id;
      runs.refresh();
    } catch (err) {
      form.showErrors(err.items || []);
      showMessage(runMessage, "error", err);
    } finally {
      button.disabled = false;
    }
  });

  new Sweeps({
    form: $("sweep-form"),
    runForm: form,
    message: $("sweep-message"),
    view: $("sweep-view"),
    onSubmitted: () => runs.refresh(),
  });
  document.body.dataset.ready = "true";
}

main();
