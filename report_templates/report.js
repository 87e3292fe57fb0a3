// Sortable tables: click a header to sort by that column (numbers by data-value, else text).
(function () {
  "use strict";
  function key(cell) {
    if (!cell) { return { num: NaN, text: "" }; }
    var raw = cell.getAttribute("data-value");
    var text = raw !== null ? raw : cell.textContent.trim();
    var num = text === "inf" ? Infinity : (text === "-inf" ? -Infinity : parseFloat(text));
    return { num: (text === "nan" || text === "") ? NaN : num, text: text.toLowerCase() };
  }
  function compare(a, b, asc) {
    var an = !isNaN(a.num), bn = !isNaN(b.num);
    var r;
    if (an && bn) { r = a.num === b.num ? 0 : (a.num < b.num ? -1 : 1); }
    else if (an !== bn) { return an ? -1 : 1; }  // missing values last either way
    else { r = a.text.localeCompare(b.text); }
    return asc ? r : -r;
  }
  function sortBy(table, th, index) {
    var asc = th.getAttribute("aria-sort") !== "ascending";
    var heads = table.tHead.rows[0].cells;
    for (var i = 0; i < heads.length; i++) { heads[i].removeAttribute("aria-sort"); }
    th.setAttribute("aria-sort", asc ? "ascending" : "descending");
    var body = table.tBodies[0];
    var rows = Array.prototype.slice.call(body.rows);
    rows.forEach(function (row, i) { row._order = i; });
    rows.sort(function (a, b) {
      return compare(key(a.cells[index]), key(b.cells[index]), asc) || (a._order - b._order);
    });
    rows.forEach(function (row) { body.appendChild(row); });
  }
  // #sort=TABLE_ID:COLUMN[:desc] sorts a table when the page opens (a link to a sorted view)
  function sortFromHash() {
    var m = /sort=([^:&]+):(\d+)(:desc)?/.exec(window.location.hash);
    if (!m) { return; }
    var table = document.getElementById(decodeURIComponent(m[1]));
    if (!table || !table.tHead) { return; }
    var index = parseInt(m[2], 10);
    var th = table.tHead.rows[0].cells[index];
    if (!th) { return; }
    sortBy(table, th, index);
    if (m[3]) { sortBy(table, th, index); }
  }
  var tables = document.querySelectorAll("table.sortable");
  Array.prototype.forEach.call(tables, function (table) {
    if (!table.tHead || !table.tBodies.length) { return; }
    var heads = table.tHead.rows[0].cells;
    Array.prototype.forEach.call(heads, function (th, index) {
      th.setAttribute("tabindex", "0");
      th.addEventListener("click", function () { sortBy(table, th, index); });
      th.addEventListener("keydown", function (e) {
        if (e.key === "Enter" || e.key === " ") { e.preventDefault(); sortBy(table, th, index); }
      });
    });
  });
  sortFromHash();
}());
