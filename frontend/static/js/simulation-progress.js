// Progress of a simulation run on the analysis page: follows the status with progress.js's
// poller and reloads the page once the simulation has finished (its results, or its reason).
"use strict";

document.addEventListener("DOMContentLoaded", () => {
  function describe(status) {
    if (status.status === "queued") return "Waiting for the simulation to start…";
    if (status.status === "running") {
      return status.step ? `Simulating: ${status.step}` : `Simulating… ${Math.round(status.progress * 100)} %`;
    }
    if (status.status === "succeeded") return "Finished: showing the result…";
    return "The simulation failed.";
  }
  document.querySelectorAll("[data-simulation-progress]").forEach((element) => {
    const done = new URL(element.dataset.doneUrl, window.location.href);
    // Only the fragment differing, assign() would not load the page again.
    const reload = () => (done.pathname + done.search === window.location.pathname + window.location.search
      ? window.location.reload()
      : window.location.assign(done.href));
    window.chamberlabProgress.follow({
      statusUrl: element.dataset.statusUrl,
      bar: element.querySelector("progress"),
      text: element.querySelector("[data-progress-text]"),
      describe,
      onSucceeded: reload,
      onFailed: reload,
    });
  });
});
