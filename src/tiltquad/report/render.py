"""A report's sections (:class:`~tiltquad.report.tables.Section`) as its two files: Markdown and one
HTML page with its contents and figures (the study's ``report.md`` and ``report.html``, the
benchmark's ``benchmark.md`` and ``benchmark.html``)."""

import html


def md_cell(value):
    """A Markdown table cell's text: a '|' escaped and line breaks as spaces (a controller named with either
    would otherwise split the table's row)."""
    return " ".join(str(value).split("\n")).replace("\r", " ").replace("|", "\\|")


def markdown(title, sections):
    out = [f"# {title}", ""]
    for sec in sections:
        out += [f"## {sec.title}", ""]
        for p in sec.paragraphs:
            out += [p, ""]
        for tab in sec.tables:
            out += [f"**{tab.caption}**", "", "| " + " | ".join(md_cell(h) for h in tab.header) + " |", "|" + "---|" * len(tab.header)]
            out += ["| " + " | ".join(md_cell(c) for c in row) + " |" for row in tab.rows]
            out += [""] + ([tab.note, ""] if tab.note else [])
        for name, caption in sec.figures:
            out += [f"![{caption}](figures/{name})", "", f"*{caption}*", ""]
    return "\n".join(out)


def slug(text):
    """An HTML id for a section title: lower case words joined by '-'."""
    import re

    return "-".join(re.findall(r"[a-z0-9]+", text.lower()))


def html_page(title, sections):
    e = html.escape
    out = ["<!DOCTYPE html>", "<html lang=\"en\"><head><meta charset=\"utf-8\">", f"<title>{e(title)}</title>",
           "<style>body{font-family:sans-serif;max-width:1100px;margin:2em auto;padding:0 1em;line-height:1.4}"
           ".wide{overflow-x:auto}table{border-collapse:collapse;margin:0.5em 0 1.5em;font-size:0.85em}td{white-space:nowrap}th,td{border:1px solid #bbb;"
           "padding:3px 7px;text-align:right}th{background:#eee}td:first-child{text-align:left}"
           "figure{margin:1em 0}img{max-width:100%}figcaption{font-style:italic}"
           "nav.toc{background:#f6f6f6;padding:0.5em 1.5em;border:1px solid #ddd}nav.toc li{margin:0.15em 0}"
           "a.top{font-size:0.8em;margin-left:0.7em;font-weight:normal}p.note{font-size:0.85em;color:#444}"
           "</style></head><body>",
           f"<h1 id=\"top\">{e(title)}</h1>",
           "<nav class=\"toc\"><strong>Contents</strong><ol>"
           + "".join(f"<li><a href=\"#{slug(sec.title)}\">{e(sec.title)}</a>"
                     + (f" ({len(sec.figures)} figure{'s' if len(sec.figures) != 1 else ''})" if sec.figures else "")
                     + "</li>" for sec in sections)
           + "</ol><p>Click a figure to open it at full size.</p></nav>"]
    for sec in sections:
        out.append(f"<h2 id=\"{slug(sec.title)}\">{e(sec.title)}<a class=\"top\" href=\"#top\">contents</a></h2>")
        out += [f"<p>{e(p)}</p>" for p in sec.paragraphs]
        for tab in sec.tables:
            out.append(f"<div class=\"wide\"><table><caption>{e(tab.caption)}</caption><thead><tr>"
                       + "".join(f"<th>{e(h)}</th>" for h in tab.header) + "</tr></thead><tbody>")
            out += ["<tr>" + "".join(f"<td>{e(str(c))}</td>" for c in row) + "</tr>" for row in tab.rows]
            out.append("</tbody></table></div>")
            if tab.note:
                out.append(f"<p class=\"note\">{e(tab.note)}</p>")
        for name, caption in sec.figures:
            out.append(f"<figure id=\"fig-{slug(name.rsplit('.', 1)[0])}\"><a href=\"figures/{e(name)}\">"
                       f"<img src=\"figures/{e(name)}\" alt=\"{e(caption)}\"></a>"
                       f"<figcaption>{e(caption)}</figcaption></figure>")
    out.append("</body></html>")
    return "\n".join(out)
