// The tree explorer of report.html: builds a node's children only when it is first expanded,
// so a page embedding many nodes opens at once. Data: the JSON in #tree-data (see html.rs).
"use strict";
(function () {
  const trees = JSON.parse(document.getElementById("tree-data").textContent);
  const fmt = (x, digits) => (x === null || x === undefined ? "–" : Number(x).toFixed(digits));

  function el(tag, cls, text) {
    const e = document.createElement(tag);
    if (cls) e.className = cls;
    if (text !== undefined) e.textContent = text;
    return e;
  }

  // Q per action: visits, Q and how many observed children each action has.
  function qTable(tree, node) {
    const t = el("table");
    const head = el("tr");
    ["action", "N", "Q", "children"].forEach((h, k) => head.appendChild(el("th", k ? "num" : "", h)));
    t.appendChild(head);
    node.q.forEach(([n, q, kids], u) => {
      const r = el("tr");
      const best = tree.actions[u] === node.greedy;
      r.appendChild(el("td", "", tree.actions[u] + (best ? " ★" : "")));
      r.appendChild(el("td", "num", String(n)));
      r.appendChild(el("td", "num", n > 0 ? fmt(q, 3) : "–"));
      r.appendChild(el("td", "num", String(kids)));
      t.appendChild(r);
    });
    return t;
  }

  // The posterior over θ cells, as bars.
  function posterior(tree, node) {
    const t = el("table");
    const head = el("tr");
    ["θ cell (mm)", "P", ""].forEach((h, k) => head.appendChild(el("th", k === 1 ? "num" : "", h)));
    t.appendChild(head);
    node.p.forEach((p, i) => {
      const r = el("tr");
      const [lo, hi] = tree.cells[i];
      r.appendChild(el("td", "", "[" + fmt(lo, 2) + ", " + fmt(hi, 2) + ")"));
      r.appendChild(el("td", "num", fmt(p, 4)));
      const cell = el("td");
      const bar = el("span", "bar");
      bar.style.width = Math.round(120 * p) + "px";
      cell.appendChild(bar);
      r.appendChild(cell);
      t.appendChild(r);
    });
    return t;
  }

  function nodeElement(tree, byParent, node) {
    const box = el("div", "node");
    box.dataset.node = String(node.id);
    const head = el("div", "head");
    const toggle = el("button", "toggle", "▸");
    toggle.type = "button";
    const kids = byParent.get(node.id) || [];
    const observed = node.q.reduce((sum, [, , k]) => sum + k, 0);
    head.appendChild(toggle);
    head.appendChild(el("span", "edge", node.parent === null ? "root: " + node.state : node.via + " → " + node.state));
    head.appendChild(el("span", "stat", "N " + node.n + " · arrivals " + node.arrivals + " · depth " + node.depth));
    if (node.greedy) head.appendChild(el("span", "stat", "greedy " + node.greedy));
    if (node.leaf) head.appendChild(el("span", "leaf", "leaf picks " + node.leaf[0] + " (J " + fmt(node.leaf[1], 2) + ")"));
    box.appendChild(head);
    const detail = el("div", "detail");
    const children = el("div", "children");
    box.appendChild(detail);
    box.appendChild(children);
    let built = false;
    toggle.addEventListener("click", () => {
      if (!built) {
        detail.appendChild(qTable(tree, node));
        detail.appendChild(posterior(tree, node));
        kids.forEach((k) => children.appendChild(nodeElement(tree, byParent, k)));
        if (observed > kids.length) {
          children.appendChild(el("div", "more", (observed - kids.length) + " less visited children not embedded"));
        }
        built = true;
      }
      box.classList.toggle("open");
      toggle.textContent = box.classList.contains("open") ? "▾" : "▸";
    });
    return box;
  }

  document.querySelectorAll(".explorer").forEach((host) => {
    const tree = trees[Number(host.dataset.tree)];
    const byParent = new Map();
    tree.nodes.forEach((n) => {
      if (n.parent === null) return;
      if (!byParent.has(n.parent)) byParent.set(n.parent, []);
      byParent.get(n.parent).push(n);
    });
    byParent.forEach((list) => list.sort((a, b) => b.n + b.arrivals - (a.n + a.arrivals) || a.id - b.id));
    const root = tree.nodes.find((n) => n.parent === null);
    if (root) host.appendChild(nodeElement(tree, byParent, root));
  });
})();
