// The visit form: a new visit's UTC offset defaults to this computer's offset on the visit date
// (daylight saving included), until the user types their own.
"use strict";

(() => {
  function offsetText(date) {
    const minutes = -date.getTimezoneOffset();
    const sign = minutes >= 0 ? "+" : "−";
    const hours = String(Math.floor(Math.abs(minutes) / 60)).padStart(2, "0");
    const rest = String(Math.abs(minutes) % 60).padStart(2, "0");
    return `${sign}${hours}:${rest}`;
  }

  document.addEventListener("DOMContentLoaded", () => {
    const offset = document.querySelector('input[name="utc_offset"][data-default-offset="browser"]');
    const moment = document.querySelector('input[name="visit_at"]');
    if (!offset || !moment) return;
    let typed = false;
    offset.addEventListener("input", () => { typed = true; });
    const follow = () => {
      if (typed) return;
      const date = moment.value ? new Date(moment.value) : new Date();
      if (!Number.isNaN(date.getTime())) offset.value = offsetText(date);
    };
    moment.addEventListener("change", follow);
    follow();
  });
})();
