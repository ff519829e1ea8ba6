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

  // Every chart drawn, with its figure as the server built it: on a window resize and
  // before printing each is laid out again for the width its box has then. The box gets the
  // height the drawing has, so a drawing never spills over the caption or the next element.
  const drawn = new Map();
  const NARROW_PX = 700;

  // The figure's layout fitted to the element's current width: the server's height (taller
  // when narrow, where the legend wraps onto more rows), a fixed width kept as a maximum.
  function fittedLayout(element, layout) {
    const box = Math.round(element.getBoundingClientRect().width) || element.clientWidth || 600;
    const narrow = box < NARROW_PX;
    const fitted = { ...layout, autosize: true };
    const base = layout.height || 420;
    fitted.height = narrow && layout.showlegend !== false ? base + 60 : base;
    if (layout.width) fitted.width = Math.min(layout.width, box);
    else delete fitted.width;
    if (narrow) {
      fitted.font = { ...(layout.font || {}), size: 12 };
      // Below the axis title, not over it: the title sits lower when tick labels wrap.
      if (layout.legend && layout.legend.y < 0) fitted.legend = { ...layout.legend, y: layout.legend.y - 0.1 };
    }
    return fitted;
  }

  function drawFigure(element, figure) {
    const config = { responsive: true, displaylogo: false, ...(figure.config || {}) };
    const layout = fittedLayout(element, figure.layout || {});
    element.style.height = `${layout.height}px`;
    drawn.set(element, figure);
    return window.Plotly.react(element, figure.data, layout, config);
  }

  // Relayout only (not react): the view a reader switched to stays switched.
  function refit() {
    drawn.forEach((figure, element) => {
      if (!element.isConnected) {
        drawn.delete(element);
        return;
      }
      const layout = fittedLayout(element, figure.layout || {});
      element.style.height = `${layout.height}px`;
      const update = { height: layout.height, font: layout.font };
      if (layout.legend) update.legend = layout.legend;
      update.width = layout.width ?? element.getBoundingClientRect().width;
      window.Plotly.relayout(element, update);
    });
  }

  let pending = null;
  function refitSoon() {
    window.clearTimeout(pending);
    pending = window.setTimeout(refit, 120);
  }
  window.addEventListener("resize", refitSoon);
  window.addEventListener("beforeprint", refit);
  window.addEventListener("afterprint", refit);
  window.matchMedia?.("print").addEventListener?.("change", refit);

  // Forms and buttons that ask before doing something that cannot be undone.
  function confirmations() {
    document.addEventListener("submit", (event) => {
      const message = event.target.dataset?.confirm;
      if (message && !window.confirm(message)) event.preventDefault();
    });
  }

  // A table wider than its box: marked so that CSS fades the hidden edge, with a line above
  // it that says it scrolls sideways; checked again on a resize and as it is scrolled.
  function scrollCues() {
    const check = (wrap) => {
      const scrolls = wrap.scrollWidth > wrap.clientWidth + 1;
      wrap.classList.toggle("scrolls", scrolls);
      wrap.classList.toggle("at-end", wrap.scrollLeft + wrap.clientWidth >= wrap.scrollWidth - 1);
      let cue = wrap.previousElementSibling;
      if (!cue?.classList.contains("scroll-cue")) {
        cue = document.createElement("p");
        cue.className = "scroll-cue";
        cue.textContent = "Scroll the table sideways to see every column →";
        wrap.before(cue);
      }
      cue.hidden = !scrolls;
      if (scrolls && !wrap.hasAttribute("tabindex")) wrap.tabIndex = 0;  // scrollable by keyboard
    };
    const all = () => document.querySelectorAll(".table-wrap").forEach(check);
    document.querySelectorAll(".table-wrap").forEach((wrap) => {
      wrap.addEventListener("scroll", () => check(wrap), { passive: true });
    });
    window.addEventListener("resize", all);
    all();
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
    scrollCues();
    confirmations();
    liveValidation();
  });

  return { request, drawCharts, drawFigure, refit, csrfToken, messageOf };
})();
window.chamberlab = chamberlab;
