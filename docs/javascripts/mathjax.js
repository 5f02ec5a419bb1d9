// MathJax 3 for the pages (pymdownx.arithmatex, generic mode: \( \) and \[ \] inside .arithmatex) and
// for the notebooks' Markdown cells rendered by mkdocs-jupyter ($ $ and $$ $$ inside .jp-RenderedMarkdown).
// Everything else is left alone, so a dollar sign in code or prose is never taken for math.
window.MathJax = {
  tex: {
    inlineMath: [["\\(", "\\)"], ["$", "$"]],
    displayMath: [["\\[", "\\]"], ["$$", "$$"]],
    processEscapes: true,
    processEnvironments: true,
    tags: "none",
  },
  options: {
    ignoreHtmlClass: ".*|",
    processHtmlClass: "arithmatex|jp-RenderedMarkdown|jp-RenderedLatex",
  },
};

// mkdocs-material's instant navigation replaces the page without reloading it: typeset again.
if (typeof document$ !== "undefined") {
  document$.subscribe(() => {
    if (window.MathJax && MathJax.startup && MathJax.typesetPromise) {
      MathJax.startup.output.clearCache();
      MathJax.typesetClear();
      MathJax.texReset();
      MathJax.typesetPromise();
    }
  });
}
