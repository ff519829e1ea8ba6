// The audit-log viewer: times in the reader's own time zone, and date filters in that zone.
"use strict";

(() => {
  const pad = (n) => String(n).padStart(2, "0");

  // The server writes times in UTC (or the offset the filter form sent); the browser knows
  // the reader's zone, daylight saving included, for each moment.
  function localText(moment) {
    return `${moment.getFullYear()}-${pad(moment.getMonth() + 1)}-${pad(moment.getDate())} ` +
      `${pad(moment.getHours())}:${pad(moment.getMinutes())}`;
  }

  function zoneLabel(offsetMin) {
    if (offsetMin === 0) return "UTC";
    const sign = offsetMin > 0 ? "+" : "−";
    const minutes = Math.abs(offsetMin);
    return `UTC${sign}${pad(Math.floor(minutes / 60))}:${pad(minutes % 60)}`;
  }

  document.addEventListener("DOMContentLoaded", () => {
    const offsetMin = -new Date().getTimezoneOffset();
    document.querySelectorAll("time[data-local-time]").forEach((element) => {
      const moment = new Date(element.getAttribute("datetime"));
      if (!Number.isNaN(moment.getTime())) element.textContent = localText(moment);
    });
    document.querySelectorAll("[data-tz-name]").forEach((element) => {
      element.textContent = `your local time (${zoneLabel(offsetMin)})`;
    });
    // The From/To days of the next search are days in the reader's zone.
    document.querySelectorAll("input[data-tz-offset]").forEach((input) => {
      input.value = String(offsetMin);
    });
  });
})();
