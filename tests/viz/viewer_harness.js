// Runs the viewer page's script in Node with a minimal stand-in for the DOM and the canvas, so that the page's
// logic (decoding, the first draw, the curve) is checked where no browser is installed (tests/viz).
// Usage: node viewer_harness.js PAGE.html [FRAME]  -> prints the body's data attributes and the curve's text as JSON.
"use strict";
const fs = require("fs");
const html = fs.readFileSync(process.argv[2], "utf8");
const pick = (id) => {
  const m = html.match(new RegExp('<script id="' + id + '"[^>]*>([\\s\\S]*?)</script>'));
  return m ? m[1] : "";
};
const script = html.match(/<script>\n([\s\S]*?)<\/script>/)[1];
const texts = [];
function context() {
  return new Proxy({}, {
    get(target, key) {
      if (key === "fillText") return (s) => texts.push(String(s));
      if (key === "measureText") return (s) => ({ width: 6 * String(s).length });
      if (key in target) return target[key];
      return () => context();
    },
    set(target, key, value) { target[key] = value; return true; },
  });
}
const elements = {};
function element(id) {
  if (!elements[id]) {
    elements[id] = {
      id, hidden: false, checked: true, value: "0", textContent: id === "artrack-meta" ? pick("artrack-meta")
        : id === "artrack-blob" ? pick("artrack-blob") : "", style: {}, dataset: {},
      clientWidth: 800, clientHeight: id === "curve" ? 120 : 480, width: 0, height: 0,
      parentNode: { style: {} }, addEventListener() {}, setPointerCapture() {},
      getContext: () => context(), getBoundingClientRect: () => ({ left: 0, top: 0, width: 800, height: 120 }),
    };
  }
  return elements[id];
}
const body = { dataset: {} };
global.document = { body, getElementById: element, addEventListener() {} };
global.window = { addEventListener() {}, devicePixelRatio: 1 };
global.location = { search: process.argv[3] ? "?frame=" + process.argv[3] : "", hash: "" };
global.requestAnimationFrame = (f) => setTimeout(() => f(Date.now()), 0);
global.performance = global.performance || { now: () => Date.now() };
eval(script);
setTimeout(() => {
  console.log(JSON.stringify({ body: body.dataset, label: element("label").textContent, texts }));
}, 500);
