"""Building blocks of self-contained pages: escaping, JSON inside <script>, the embedded plotly bundle, the frame.

plotly's offline bundle (4.8 MB) is embedded gzip-compressed and base64-encoded (2 MB) and unpacked in the browser
with DecompressionStream (Chromium 80+, Firefox 113+, Safari 16.4+): embedded plain it alone would take a part's
report over the 5 MB it may have. Nothing is loaded from the network.
"""
from __future__ import annotations

import base64
import gzip
import html
from functools import lru_cache

import plotly.io as pio

_JSON_IN_SCRIPT = str.maketrans({"<": "\\u003c", ">": "\\u003e", "&": "\\u0026", "\u2028": "\\u2028",
                                 "\u2029": "\\u2029"})

STYLE = """
body { font-family: system-ui, -apple-system, "Segoe UI", Roboto, sans-serif; margin: 0 auto; max-width: 1400px;
       padding: 0 1.5rem 3rem; color: #222; }
h1 { font-size: 1.5rem; margin: 1.2rem 0 0.2rem; word-break: break-all; } h2 { font-size: 1.15rem; margin-top: 2rem; }
.sub { color: #666; margin: 0 0 1rem; word-break: break-all; }
.figures { display: grid; grid-template-columns: repeat(auto-fill, minmax(210px, 1fr)); gap: 0.6rem; }
.figure { border: 1px solid #ddd; border-radius: 6px; padding: 0.5rem 0.7rem; background: #fafafa; }
.figure .label { color: #666; font-size: 0.8rem; }
.figure .value { font-size: 1.15rem; font-weight: 600; overflow-wrap: anywhere; }
.figure .note { color: #666; font-size: 0.78rem; word-break: break-word; }
.good { color: #1b7f3b; } .bad { color: #c0392b; } .warn { color: #b7791f; }
table { border-collapse: collapse; font-size: 0.9rem; } th, td { border-bottom: 1px solid #e3e3e3;
  padding: 0.25rem 0.6rem; text-align: left; vertical-align: top; } th { background: #f2f2f2; }
td.num, th.num { text-align: right; font-variant-numeric: tabular-nums; }
ul.problems li { margin: 0.2rem 0; word-break: break-word; }
.plots { display: grid; grid-template-columns: repeat(auto-fill, minmax(560px, 1fr)); gap: 1rem; }
.hint { color: #666; font-size: 0.85rem; } #load-error { color: #c0392b; font-weight: 600; }
"""

LOADER = """
(async () => {
  const packed = document.getElementById("plotly-gz").textContent.trim();
  const bytes = Uint8Array.from(atob(packed), c => c.charCodeAt(0));
  const stream = new Blob([bytes]).stream().pipeThrough(new DecompressionStream("gzip"));
  const code = await new Response(stream).text();
  const script = document.createElement("script");
  script.textContent = code;
  document.head.appendChild(script);
  for (const el of document.querySelectorAll("script.ocmg-figure")) {
    const fig = JSON.parse(el.textContent);
    await Plotly.newPlot(el.dataset.target, fig.data, fig.layout,
                         {displaylogo: false, responsive: true, showLink: false});
  }
  document.body.dataset.plotted = "yes";
})().catch(err => {
  document.getElementById("load-error").textContent =
    "The plots could not be drawn (" + err + "); open this file in a current browser.";
  document.body.dataset.plotted = "failed";
  throw err;
});
"""


def esc(value) -> str:
    """Text for HTML content or attributes."""
    return html.escape(str(value), quote=True)


@lru_cache(maxsize=1)
def plotly_bundle_b64() -> str:
    """plotly.js, gzip-compressed, base64 (computed once per process)."""
    from plotly.offline import get_plotlyjs

    return base64.b64encode(gzip.compress(get_plotlyjs().encode(), 9, mtime=0)).decode("ascii")


def figure_block(fig, div_id: str) -> str:
    """A div and the figure's JSON for the loader to draw into it (<, >, & in the JSON as \\u escapes, so no text
    in it can end the <script> element)."""
    blob = pio.to_json(fig, validate=False, pretty=False).translate(_JSON_IN_SCRIPT)
    return (f'<div id="{esc(div_id)}" class="plot"></div>\n'
            f'<script type="application/json" class="ocmg-figure" data-target="{esc(div_id)}">{blob}</script>')


def page(title: str, body: str, with_plotly: bool, script: str = "") -> str:
    """A whole HTML document. title and body must already be escaped."""
    bundle = (f'<script id="plotly-gz" type="application/octet-stream">{plotly_bundle_b64()}</script>\n'
              f"<script>{LOADER}</script>") if with_plotly else ""
    extra = f"<script>{script}</script>" if script else ""
    return (f'<!DOCTYPE html>\n<html lang="en"><head><meta charset="utf-8">\n'
            f'<meta name="viewport" content="width=device-width, initial-scale=1">\n'
            f'<meta http-equiv="Content-Security-Policy" content="default-src \'none\'; '
            f"script-src 'unsafe-inline' 'unsafe-eval'; style-src 'unsafe-inline'; img-src data: blob:; "
            f"font-src data:; connect-src data: blob:; worker-src blob:; child-src blob:\">\n"
            f"<title>{title}</title>\n<style>{STYLE}</style></head>\n"
            f'<body>\n<p id="load-error"></p>\n{body}\n{bundle}\n{extra}\n</body></html>\n')
