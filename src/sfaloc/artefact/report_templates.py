"""Templates and style sheets of the HTML report (:func:`sfaloc.artefact.report.build_report`).

Kept as Python strings rather than template files so that they are part of the package
without package-data declarations. ``NOTEBOOK`` extends nbconvert's lab template (rendered by
nbconvert's own Jinja environment); ``INDEX`` and ``FIGURES`` are plain Jinja2 pages with
autoescaping, rendered by :func:`render_page`.
"""
from __future__ import annotations

import jinja2

#: Added after the lab template's CSS in every notebook page.
NOTEBOOK_CSS = """
main { max-width: 1100px; margin: 0 auto; padding: 0 16px 32px; box-sizing: border-box; }
/* wide outputs scroll instead of being cut, images fit the page */
.jp-OutputArea-child { max-width: 100%; }
.jp-OutputArea-output { min-width: 0; overflow-x: auto; }
.jp-OutputArea-output pre { overflow-x: auto; white-space: pre; }
.jp-RenderedHTMLCommon { overflow-x: auto; }
.jp-InputArea-editor { min-width: 0; overflow-x: auto; }
img { max-width: 100%; height: auto; }
""" + """
nav.sfaloc-nav { display: grid; grid-template-columns: minmax(0, 1fr) auto minmax(0, 1fr); gap: 1.5em;
  font: 14px/1.5 system-ui, -apple-system, "Segoe UI", Helvetica, Arial, sans-serif; padding: 10px 0;
  border-bottom: 1px solid #d0d7de; margin-bottom: 12px; }
nav.sfaloc-nav > span { white-space: nowrap; overflow: hidden; text-overflow: ellipsis; }
nav.sfaloc-nav > span:last-child { text-align: right; }
nav.sfaloc-nav.bottom { border-bottom: none; border-top: 1px solid #d0d7de; margin: 24px 0 0; }
nav.sfaloc-nav a { color: #0550ae; text-decoration: none; }
nav.sfaloc-nav a:hover { text-decoration: underline; }
p.sfaloc-meta { font: 13px/1.4 system-ui, -apple-system, "Segoe UI", Helvetica, Arial, sans-serif; color: #57606a;
  margin: 0 0 12px; }
nav.sfaloc-nav .disabled { color: #8c959f; }
"""

#: The notebook pages: nbconvert's lab template with the CSS above and a navigation bar at the
#: top and bottom. ``resources.sfaloc`` holds ``index``, ``prev`` and ``next`` (each ``None`` or
#: ``{"href", "title"}``) and ``css``.
NOTEBOOK = """{%- extends 'index.html.j2' -%}
{%- macro nav(where) -%}
{%- set s = resources.sfaloc -%}
<nav class="sfaloc-nav {{ where }}" aria-label="report navigation">
<span>{% if s.prev %}<a href="{{ s.prev.href | escape }}" rel="prev" title="{{ s.prev.title | escape }}">&larr; {{ s.prev.title | escape }}</a>{% else %}<span class="disabled">&larr; (first notebook)</span>{% endif %}</span>
<span><a href="{{ s.index | escape }}">Report index</a> &middot; <a href="{{ s.figures | escape }}">All figures and tables</a></span>
<span>{% if s.next %}<a href="{{ s.next.href | escape }}" rel="next" title="{{ s.next.title | escape }}">{{ s.next.title | escape }} &rarr;</a>{% else %}<span class="disabled">(last notebook) &rarr;</span>{% endif %}</span>
</nav>
{%- endmacro -%}
{%- block html_head_js_requirejs -%}{%- endblock html_head_js_requirejs -%}
{%- block html_head_js_mathjax -%}
{{ super() }}
<script type="text/javascript">
// the report's own MathJax has the STIX-Web fonts only: use them, not the TeX fonts it would look for first
if (window.MathJax) { MathJax.Hub.Config({"HTML-CSS": {availableFonts: [], preferredFont: null, webFont: "STIX-Web", imageFont: null}}); }
</script>
{%- endblock html_head_js_mathjax -%}
{%- block html_head_css -%}
<style type="text/css">{{ resources.sfaloc.css }}</style>
{%- endblock html_head_css -%}
{%- block body_header -%}
{{ super() }}
{{ nav("top") }}
{%- if resources.sfaloc.meta %}<p class="sfaloc-meta">{{ resources.sfaloc.meta | escape }}</p>{% endif %}
{%- endblock body_header -%}
{% block body_footer %}
{{ nav("bottom") }}
{{ super() }}
{% endblock body_footer %}
"""

#: The style of the index and figures pages.
PAGE_CSS = """
body { font: 16px/1.55 system-ui, -apple-system, "Segoe UI", Roboto, Helvetica, Arial, sans-serif; color: #1f2328;
  margin: 0; background: #fff; }
main { max-width: 1100px; margin: 0 auto; padding: 8px 24px 48px; }
h1 { font-size: 1.9em; line-height: 1.25; margin: 0.6em 0 0.4em; }
h2 { font-size: 1.4em; margin: 1.6em 0 0.5em; padding-bottom: 0.2em; border-bottom: 1px solid #d0d7de; }
h3 { font-size: 1.1em; margin: 1.4em 0 0.4em; }
a { color: #0550ae; }
code { font-family: ui-monospace, SFMono-Regular, Menlo, Consolas, monospace; font-size: 0.9em;
  background: #f6f8fa; padding: 0.1em 0.3em; border-radius: 4px; }
.lead { font-size: 1.05em; }
.meta { color: #57606a; font-size: 0.9em; }
nav.top { font-size: 14px; padding: 10px 0; border-bottom: 1px solid #d0d7de; }
ol.toc > li { margin: 0.5em 0; }
ol.toc > li > a { font-weight: 600; }
ol.toc ul { list-style: none; margin: 0.1em 0 0; padding: 0; font-size: 0.93em; }
ol.toc ul li { display: inline; }
ol.toc ul li + li::before { content: " · "; color: #8c959f; }
.scroll { overflow-x: auto; max-width: 100%; }
table { border-collapse: collapse; margin: 0.6em 0 1em; font-size: 0.92em; }
th, td { border: 1px solid #d0d7de; padding: 5px 9px; vertical-align: top; text-align: left; }
th { background: #f6f8fa; }
tr:nth-child(even) td { background: #fbfcfd; }
table.claims { width: 100%; }
table.claims td:first-child { width: 26%; }
/* the verdict wraps: kept on one line, C5's "supported on x86 only (no ARM board measured)"
   took a third of the table's width from the evidence */
table.claims td:nth-child(2) { width: 15%; }
figure { margin: 1.2em 0 2em; }
figure img { max-width: 100%; max-height: 640px; width: auto; height: auto; border: 1px solid #eaeef2; }
figcaption { color: #424a53; font-size: 0.92em; margin-top: 0.3em; }
ul.files { columns: 2 22em; }
ul.groups { padding-left: 1.2em; }
details > summary { cursor: pointer; color: #0550ae; margin: 0.3em 0; }
"""

#: The frame every page of ours shares; INDEX and FIGURES fill its ``body`` block.
PAGE = """<!DOCTYPE html>
<html lang="en">
<head>
<meta charset="utf-8">
<meta name="viewport" content="width=device-width, initial-scale=1.0">
<title>{{ title }}</title>
<style>{{ css | safe }}</style>
</head>
<body>
{% block body %}{% endblock %}
</body>
</html>
"""

INDEX = """{% extends "page" %}{% block body %}
<main>
<h1>{{ title }}</h1>
<p class="lead">{{ intro }}</p>
<p class="meta">Profile <code>{{ profile }}</code>: parameters from <code>params/{{ profile }}.yaml</code>;
executed notebooks from <code>{{ build }}</code>, figures and tables from <code>{{ figures }}</code>.
{%- if pdf %} The claims, every figure and the key tables, numbered, as one PDF: <a href="{{ pdf }}">{{ pdf }}</a>.{% endif %}</p>

<h2 id="contents">Contents</h2>
<ol class="toc">
{%- for nb in notebooks %}
<li><a href="{{ nb.href }}">{{ nb.title }}</a>
{%- if nb.sections %}
<ul>
{%- for s in nb.sections %}
<li><a href="{{ nb.href }}#{{ s.id }}">{{ s.title }}</a></li>
{%- endfor %}
</ul>
{%- endif %}
</li>
{%- endfor %}
<li><a href="figures.html">All figures and tables</a></li>
</ol>

<h2 id="claims">The paper's claims and our evidence</h2>
<div class="scroll">
{{ claims | safe }}
</div>
<p class="meta">Also as Markdown: <a href="figures/claims.md">figures/claims.md</a>.</p>

<h2 id="method-names">Method names</h2>
<p>The names in the tables and figures, once in words (a <code>+readout</code> after a name is ours, beyond the paper).</p>
<table class="glossary">
{%- for name, meaning in glossary %}
<tr><td><code>{{ name }}</code></td><td>{{ meaning }}</td></tr>
{%- endfor %}
</table>

<h2 id="key-figures">Key figures</h2>
{%- for f in key_figures %}
<figure>
<a href="{{ f.src }}"><img src="{{ f.src }}" alt="{{ f.name }}"></a>
<figcaption>{{ f.caption }}{% if f.notebook %} (<a href="{{ f.cell or f.notebook.href }}">{{ f.notebook.title }}{% if f.cell %}, the cell that made it{% endif %}</a>){% endif %}</figcaption>
</figure>
{%- else %}
<p>No key figure has been produced yet.</p>
{%- endfor %}
<p><a href="figures.html">All figures and tables of this profile</a></p>
</main>
{% endblock %}"""

FIGURES = """{% extends "page" %}{% block body %}
{%- macro count(n, word) %}{{ n }} {{ word }}{{ "" if n == 1 else "s" }}{% endmacro %}
<main>
<nav class="top"><a href="index.html">&larr; Report index</a></nav>
<h1>{{ title }}</h1>
<p class="meta">Every figure (PNG shown, PDF linked) and table (Markdown rendered, CSV linked) in
<code>{{ figures }}</code>, copied into <code>figures/</code> next to this page, grouped by the notebook
that wrote it (<code>fig-06-…</code>: notebook 06). Click a figure for its full size.</p>
<ul class="groups">
{%- for g in groups %}
<li><a href="#{{ g.id }}">{{ g.title }}</a> ({{ count(g.figs | length, "figure") }}, {{ count(g.tables | length, "table") }})</li>
{%- endfor %}
<li><a href="#files">Result and provenance files</a> ({{ files | length }})</li>
</ul>
{%- for g in groups %}

<h2 id="{{ g.id }}">{{ g.title }}</h2>
{%- if g.notebook %}
<p class="meta">The notebook: <a href="{{ g.notebook.href }}">{{ g.notebook.href }}</a></p>
{%- endif %}
{%- for f in g.figs %}
<figure id="{{ f.id }}">
<a href="{{ f.src }}"><img src="{{ f.src }}" alt="{{ f.name }}" loading="lazy"></a>
<figcaption><code>{{ f.name }}</code> &middot; <a href="{{ f.src }}">PNG</a>{% if f.pdf %} &middot; <a href="{{ f.pdf }}">PDF</a>{% endif %}{% if f.cell %} &middot; <a href="{{ f.cell }}">the cell that made it</a>{% endif %}</figcaption>
</figure>
{%- endfor %}
{%- for t in g.tables %}
<h3 id="{{ t.id }}"><code>{{ t.name }}</code></h3>
{%- if t.rows > 15 %}
<details><summary>{{ t.rows }} rows</summary>
{%- endif %}
<div class="scroll">
{{ t.html | safe }}
</div>
{%- if t.rows > 15 %}
</details>
{%- endif %}
<p class="meta">{% if t.csv %}<a href="{{ t.csv }}">CSV</a> &middot; {% endif %}<a href="{{ t.src }}">Markdown</a>{% if t.cell %} &middot; <a href="{{ t.cell }}">the cell that made it</a>{% endif %}</p>
{%- endfor %}
{%- endfor %}

<h2 id="files">Result and provenance files</h2>
<p class="meta">Machine-readable results, and for every notebook the parameters, seeds, dataset checksums
and package versions its files were made with.</p>
<ul class="files">
{%- for f in files %}
<li><a href="{{ f.src }}">{{ f.name }}</a></li>
{%- endfor %}
</ul>
</main>
{% endblock %}"""

_ENV = jinja2.Environment(loader=jinja2.DictLoader({"page": PAGE}), autoescape=True, keep_trailing_newline=True,
                          undefined=jinja2.StrictUndefined)


def render_page(template: str, **context) -> str:
    """``template`` (``INDEX`` or ``FIGURES``) rendered with ``context`` (autoescaped)."""
    return _ENV.from_string(template).render(css=PAGE_CSS, **context)
