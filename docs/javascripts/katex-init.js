// Render the maths that pymdownx.arithmatex (generic mode) marks, with the KaTeX bundled beside this file.
// mkdocs-material's instant navigation swaps pages without reloading: document$ fires on every page.
function mpadaptRenderMath(body) {
  renderMathInElement(body, {
    delimiters: [
      { left: "$$", right: "$$", display: true },
      { left: "\\[", right: "\\]", display: true },
      { left: "\\(", right: "\\)", display: false },
      { left: "$", right: "$", display: false },
    ],
    throwOnError: false,
  });
}
if (typeof document$ !== "undefined") {
  document$.subscribe(({ body }) => mpadaptRenderMath(body));
} else {
  document.addEventListener("DOMContentLoaded", () => mpadaptRenderMath(document.body));
}
