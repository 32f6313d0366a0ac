// vistrack report pages (vistrack.baselines.reports.html_page): sortable tables, facet filters,
// expandable rows. Plain JavaScript, no library, no network.
"use strict";
(function () {
  function sortKey(cell, numeric) {
    const v = cell ? cell.dataset.sort : "";
    if (v === undefined || v === "") return null;
    if (!numeric) return v.toLowerCase();
    const x = parseFloat(v);
    return Number.isNaN(x) ? null : x;
  }

  // Sort a table's row groups (one tbody per row and its details) by one column; missing values last.
  function sortTable(th) {
    const table = th.closest("table");
    const col = th.cellIndex;
    const numeric = th.dataset.type === "num";
    const dir = th.getAttribute("aria-sort") === "ascending" ? -1 : 1;
    for (const h of table.tHead.rows[0].cells) h.removeAttribute("aria-sort");
    th.setAttribute("aria-sort", dir === 1 ? "ascending" : "descending");
    const keyed = Array.from(table.tBodies, (g, i) => [sortKey(g.rows[0].cells[col], numeric), i, g]);
    keyed.sort(function (a, b) {
      if (a[0] === null || b[0] === null) return (a[0] === null) - (b[0] === null) || a[1] - b[1];
      return a[0] < b[0] ? -dir : a[0] > b[0] ? dir : a[1] - b[1];
    });
    for (const item of keyed) table.appendChild(item[2]);
  }

  function toggle(tr, open) {
    const details = tr.nextElementSibling;
    if (!details || !details.classList.contains("details")) return;
    const show = open === undefined ? details.hidden : open;
    details.hidden = !show;
    tr.setAttribute("aria-expanded", String(show));
  }

  // Hide every element tagged (data-f-NAME) with a facet value that is unchecked.
  function applyFacets() {
    const chosen = {};
    for (const fs of document.querySelectorAll("fieldset.facet")) {
      chosen[fs.dataset.facet] = new Set(Array.from(fs.querySelectorAll("input:checked"), (i) => i.value));
    }
    const names = Object.keys(chosen);
    if (!names.length) return;
    for (const el of document.querySelectorAll(names.map((n) => "[data-f-" + n + "]").join(","))) {
      const hidden = names.some((n) => el.hasAttribute("data-f-" + n) && !chosen[n].has(el.getAttribute("data-f-" + n)));
      el.classList.toggle("facet-hidden", hidden);
    }
  }

  function openHash() {
    if (!location.hash) return;
    const el = document.getElementById(decodeURIComponent(location.hash.slice(1)));
    if (!el) return;
    const group = el.closest("tbody.group");
    if (group) toggle(group.rows[0], true);
    el.scrollIntoView();
  }

  document.addEventListener("click", function (ev) {
    const sort = ev.target.closest("button.sort");
    if (sort) return sortTable(sort.closest("th"));
    const all = ev.target.closest("button.facet-all");
    if (all) {
      for (const box of all.closest("fieldset").querySelectorAll("input")) box.checked = true;
      return applyFacets();
    }
    if (ev.target.closest("a, button, input, label, summary")) return;
    const tr = ev.target.closest("tr.opener");
    if (tr) toggle(tr);
  });
  document.addEventListener("keydown", function (ev) {
    if ((ev.key === "Enter" || ev.key === " ") && ev.target.matches("tr.opener")) {
      ev.preventDefault();
      toggle(ev.target);
    }
  });
  document.addEventListener("change", function (ev) {
    if (ev.target.closest("fieldset.facet")) applyFacets();
  });
  window.addEventListener("hashchange", openHash);
  applyFacets();
  openHash();
})();
