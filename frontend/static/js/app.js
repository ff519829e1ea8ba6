// chamberlab's page behaviour, shared by every page. No inline scripts exist (the CSP forbids
// them): pages describe what they need with data- attributes and JSON blocks, read here.
"use strict";

const chamberlab = (() => {
  const csrfToken = () => document.querySelector('meta[name="csrf-token"]')?.content ?? "";

  // fetch() with the page's CSRF token, and errors as readable messages.
  async function request(url, options = {}) {
    const headers = new Headers(options.headers || {});
    headers.set("X-CSRF-Token", csrfToken());
    headers.set("Accept", "application/json");
    const response = await fetch(url, { credentials: "same-origin", ...options, headers });
    const type = response.headers.get("content-type") || "";
    const body = type.includes("json") ? await response.json() : await response.text();
    if (!response.ok) {
      const error = new Error(messageOf(body, response.status));
      error.status = response.status;
      error.body = body;
      throw error;
    }
    return body;
  }

  function messageOf(body, status) {
    if (body && typeof body === "object") {
      if (typeof body.detail === "string") return body.detail;
      if (Array.isArray(body.detail)) {
        return body.detail.map((e) => `${(e.loc || []).slice(-1)[0] ?? "value"}: ${e.msg}`).join("; ");
      }
    }
    if (status >= 500) return "The server could not answer; please try again in a moment.";
    return `The request was refused (${status}).`;
  }

  // Charts: <div data-figure="ID"> drawn from <script type="application/json" id="ID">.
  function drawCharts(root = document) {
    if (!window.Plotly) return;
    root.querySelectorAll("[data-figure]").forEach((element) => {
      const source = document.getElementById(element.dataset.figure);
      if (!source) return;
      const figure = JSON.parse(source.textContent);
      drawFigure(element, figure);
    });
  }

  function drawFigure(element, figure) {
    const config = { responsive: true, displaylogo: false, ...(figure.config || {}) };
    return window.Plotly.react(element, figure.data, figure.layout, config);
  }

  // Forms and buttons that ask before doing something that cannot be undone.
  function confirmations() {
    document.addEventListener("submit", (event) => {
      const message = event.target.dataset?.confirm;
      if (message && !window.confirm(message)) event.preventDefault();
    });
  }

  // Values are checked as they are typed, with the browser's constraint messages in words.
  function liveValidation() {
    document.addEventListener("input", (event) => showValidity(event.target));
    document.addEventListener("change", (event) => showValidity(event.target));
  }

  function showValidity(input) {
    if (!(input instanceof HTMLInputElement || input instanceof HTMLSelectElement)) return;
    const slot = input.id ? document.getElementById(`e-${input.name}`) : null;
    if (!slot) return;
    const field = input.closest(".field");
    const message = input.validity.valid ? "" : explain(input);
    slot.textContent = message;
    field?.classList.toggle("has-error", message !== "");
  }

  function explain(input) {
    const v = input.validity;
    const unit = input.dataset.unit ? ` ${input.dataset.unit}` : "";
    if (v.valueMissing) return "Required.";
    if (v.badInput || v.typeMismatch) return "Not a valid value.";
    if (v.rangeUnderflow) return `Must be at least ${input.min}${unit}.`;
    if (v.rangeOverflow) return `Must be at most ${input.max}${unit}.`;
    if (v.patternMismatch) return input.title || "Not in the expected format.";
    return input.validationMessage;
  }

  document.addEventListener("DOMContentLoaded", () => {
    drawCharts();
    confirmations();
    liveValidation();
  });

  return { request, drawCharts, drawFigure, csrfToken, messageOf };
})();
window.chamberlab = chamberlab;
