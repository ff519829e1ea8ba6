// Progress of an analysis run: polls the run's status and fills the bar; on success it opens
// the analysis page, on failure it shows the reason. Used by [data-run-progress] elements and
// by upload.js after a confirmed upload.
"use strict";

const chamberlabProgress = (() => {
  const POLL_MS = 800;

  function describe(status) {
    if (status.status === "queued") return "Waiting for the analysis to start…";
    if (status.status === "running") return `Analysing… ${Math.round(status.progress * 100)} %`;
    if (status.status === "succeeded") return "Finished: opening the analysis…";
    return "The analysis failed.";
  }

  // Poll statusUrl until the run has finished; bar is a <progress>, text an element for words
  // (given by ``words``, the analysis's by default).
  function follow({ statusUrl, bar, text, onSucceeded, onFailed, describe: words = describe }) {
    let stopped = false;
    async function poll() {
      if (stopped) return;
      try {
        const status = await window.chamberlab.request(statusUrl);
        bar.value = status.progress;
        bar.textContent = `${Math.round(status.progress * 100)} %`;
        text.textContent = words(status);
        if (status.status === "succeeded") return onSucceeded(status);
        if (status.status === "failed") return onFailed(status);
      } catch (error) {
        text.textContent = `Could not read the progress (${error.message}); trying again…`;
      }
      window.setTimeout(poll, POLL_MS);
    }
    poll();
    return () => { stopped = true; };
  }

  function failureNotice(message) {
    const notice = document.createElement("div");
    notice.className = "notice notice-error";
    notice.setAttribute("role", "alert");
    const line = document.createElement("p");
    const strong = document.createElement("strong");
    strong.textContent = "The analysis failed. ";
    line.append(strong, message || "No reason was recorded.");
    notice.append(line);
    return notice;
  }

  document.addEventListener("DOMContentLoaded", () => {
    document.querySelectorAll("[data-run-progress]").forEach((element) => {
      follow({
        statusUrl: element.dataset.statusUrl,
        bar: element.querySelector("progress"),
        text: element.querySelector("[data-progress-text]"),
        onSucceeded: () => window.location.assign(element.dataset.doneUrl),
        onFailed: (status) => element.replaceWith(failureNotice(status.error)),
      });
    });
  });

  return { follow, failureNotice };
})();
window.chamberlabProgress = chamberlabProgress;
