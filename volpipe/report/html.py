"""One self-contained HTML page per config: images relative to the page or embedded.

The page has a fixed section order (ids in brackets, for links and tests): contents,
per scene and run [``scene-<name>-<run>``] the composed figure (renders with labels and
legends, with links to its PDF/SVG), the thumbnails over timesteps, the animation (its poster
the first thumbnail) and the contact sheet, the comparisons (volpipe | each VTK mapper side by side, the ΔE00
heatmaps, the metrics table), the transfer functions and colormaps; then the sweeps
[``sweeps``, when given], the timings [``timings``] and provenance [``provenance``].
No scripts, no external style sheets.
"""
from __future__ import annotations

import base64
import html
import math
import mimetypes
import os
from pathlib import Path

from ..metrics import METRIC_KEYS

__all__ = ["render_html"]

_CSS = """
body{font:14px/1.45 system-ui,sans-serif;margin:0 auto;max-width:1400px;padding:0 1.5em 3em;
color:#222;background:#fafafa}
h1{margin:.8em 0 .2em}h2{border-bottom:2px solid #ccd;padding-bottom:.2em;margin-top:2em}
h3{margin:1.4em 0 .4em}
nav ul{columns:3;list-style:none;padding:0}
.strip{display:flex;flex-wrap:wrap;gap:8px}
figure{margin:0;background:#fff;border:1px solid #ddd;padding:4px}
figure img,figure video{display:block;max-width:100%}
figcaption{font-size:12px;color:#555;text-align:center;padding-top:2px}
.thumb img{width:140px}
.wide img{width:100%;max-width:1100px}
.side{display:grid;grid-template-columns:repeat(auto-fit,minmax(220px,1fr));gap:8px}
.cmp img,figure video{width:100%;image-rendering:pixelated}
table{border-collapse:collapse;margin:.5em 0;background:#fff}
th,td{border:1px solid #ccc;padding:3px 8px;text-align:right}
th{background:#eef}td.l,th.l{text-align:left}
pre{background:#fff;border:1px solid #ddd;padding:.6em;overflow:auto;max-height:30em}
.note{color:#666;font-size:12px}
"""

_METRIC_LABELS = {
    "rmse": "RMSE (linear RGB)", "psnr_db": "PSNR dB", "ssim": "SSIM (L*)",
    "delta_e2000_mean": "ΔE00 mean", "delta_e2000_p95": "ΔE00 p95",
    "delta_e2000_max": "ΔE00 max", "flip_mean": "FLIP mean",
}


def _e(text) -> str:
    return html.escape(str(text), quote=True)


class _Media:
    """Turns file paths into ``src`` values: relative to the page or data URIs."""

    def __init__(self, page: Path, embed: bool):
        self.page_dir = page.resolve().parent
        self.embed = embed

    def src(self, path: Path) -> str:
        path = Path(path).resolve()
        if self.embed:
            mime = mimetypes.guess_type(path.name)[0] or "application/octet-stream"
            data = base64.b64encode(path.read_bytes()).decode("ascii")
            return f"data:{mime};base64,{data}"
        rel = os.path.relpath(path, self.page_dir)
        return _e(Path(rel).as_posix())

    def img(self, path: Path, caption: str, *, cls: str = "") -> str:
        c = f' class="{cls}"' if cls else ""
        return (f'<figure{c}><img src="{self.src(path)}" alt="{_e(caption)}" loading="lazy">'
                f"<figcaption>{_e(caption)}</figcaption></figure>")

    def video(self, path: Path, caption: str, *, poster: Path | None = None) -> str:
        if path.suffix.lower() == ".gif":
            return self.img(path, caption)
        mime = "video/webm" if path.suffix.lower() == ".webm" else "video/mp4"
        pa = f' poster="{self.src(poster)}"' if poster is not None else ""
        return (f'<figure><video controls loop muted preload="metadata"{pa}>'
                f'<source src="{self.src(path)}" type="{mime}"></video>'
                f"<figcaption>{_e(caption)}</figcaption></figure>")


def _fmt(v) -> str:
    if isinstance(v, bool) or v is None:
        return _e(v)
    if isinstance(v, (int, float)):
        if math.isinf(v):
            return "∞" if v > 0 else "−∞"
        if math.isnan(v):
            return "NaN"
        return f"{v:.4g}"
    return _e(v)


def _metrics_table(comparison: dict) -> str:
    refs = comparison["references"]
    if not refs:
        return ""
    head = "".join(f"<th>{_e(_METRIC_LABELS[k])}</th>" for k in METRIC_KEYS)
    rows = []
    for ref in refs:
        m = ref["metrics"]
        cells = "".join(f"<td>{_fmt(m.get(k))}</td>" for k in METRIC_KEYS)
        rows.append(f'<tr><td class="l">volpipe vs pyvista {_e(ref["mapper"])}</td>{cells}</tr>')
    return (f'<table class="metrics"><thead><tr><th class="l">pair</th>{head}</tr></thead>'
            f"<tbody>{''.join(rows)}</tbody></table>"
            '<p class="note">Both images composited over the background; RMSE/PSNR in linear '
            "RGB, SSIM on CIE L*, CIEDE2000 on CIE Lab (D65), FLIP (LDR) on sRGB; see "
            "docs/compare.md.</p>")


def _timings_rows(manifest: dict) -> list[str]:
    rows = []
    for sc in manifest["scenes"]:
        for cmp in sc["comparisons"]:
            ours = cmp["volpipe"]["render_ms"]
            for ref in cmp["references"] or [None]:
                theirs = ref["render_ms"] if ref else None
                ratio = (f"{theirs / ours:.3g}" if ours and theirs is not None and ours > 0
                         else "")
                rows.append(
                    f'<tr><td class="l">{_e(sc["name"])}</td><td>{cmp["timestep"]}</td>'
                    f"<td>{_fmt(ours) if ours is not None else ''}</td>"
                    f'<td class="l">{_e(ref["mapper"]) if ref else ""}</td>'
                    f"<td>{_fmt(theirs) if theirs is not None else ''}</td><td>{ratio}</td></tr>")
    return rows


def _scene_id(sc: dict) -> str:
    """``scene-<name>`` or ``scene-<name>-<run>``: unique when a scene shows several runs."""
    return _e(f"scene-{sc['name']}" + (f"-{sc['run']}" if sc.get("run") else ""))


def render_html(manifest: dict, page: str | os.PathLike, *, provenance: dict,
                embed: bool = False) -> str:
    """The HTML text of the report page for a checked manifest.

    Parameters
    ----------
    manifest : dict
        What :func:`volpipe.report.manifest.check_manifest` returned.
    page : str or os.PathLike
        Where the page will be written: media paths are made relative to its folder.
    provenance : dict
        What :func:`volpipe.report.provenance.gather` returned (shown in a table).
    embed : bool, default False
        Inline every image and video as a data URI (one self-contained file).

    Returns
    -------
    str
        The whole page (UTF-8 HTML5, one inline stylesheet).
    """
    media = _Media(Path(page), embed)
    title = manifest["title"]
    cfg = manifest["config"]
    parts = [f'<!DOCTYPE html><html lang="en"><head><meta charset="utf-8">'
             f'<meta name="viewport" content="width=device-width,initial-scale=1">'
             f"<title>{_e(title)}</title><style>{_CSS}</style></head><body>",
             f"<h1>{_e(title)}</h1>"]
    if cfg.get("name") or cfg.get("path"):
        parts.append(f'<p class="note">config {_e(cfg.get("name", ""))} '
                     f'{_e(cfg.get("path", ""))}</p>')
    toc = [f'<li><a href="#{_scene_id(s)}">{_e(s["name"])}'
           f'{" · " + _e(s["run"]) if s["run"] else ""}</a></li>' for s in manifest["scenes"]]
    if manifest.get("sweeps"):
        toc.append('<li><a href="#sweeps">Sweeps</a></li>')
    toc += ['<li><a href="#timings">Timings</a></li>',
            '<li><a href="#provenance">Provenance</a></li>']
    parts.append(f'<nav id="contents"><ul>{"".join(toc)}</ul></nav>')

    for sc in manifest["scenes"]:
        label = sc["name"] + (f" · {sc['run']}" if sc["run"] else "")
        sid = _scene_id(sc)
        parts.append(f'<section id="{sid}"><h2>{_e(label)}</h2>')
        if sc.get("figure"):
            links = " · ".join(f'<a href="{media.src(f)}" download>{_e(Path(f).suffix[1:].upper())}</a>'
                               for f in sc.get("figure_files") or [])
            parts.append("<h3>Figure</h3>" + media.img(
                sc["figure"], "timesteps with their labels and legends (colour under the opacity "
                "curve, over the data's histogram)", cls="wide")
                + (f'<p class="note">for papers: {links}</p>' if links else ""))
        if sc["thumbnails"]:
            thumbs = "".join(media.img(t["image"], f"t = {t['timestep']}", cls="thumb")
                             for t in sc["thumbnails"])
            parts.append(f'<h3>Timesteps</h3><div class="strip thumbs">{thumbs}</div>')
        if sc["animation"] or sc["contact_sheet"]:
            parts.append('<h3>Animation and contact sheet</h3><div class="side">')
            if sc["animation"]:
                poster = sc.get("poster") or (sc["thumbnails"][0]["image"] if sc["thumbnails"]
                                              else None)
                parts.append(media.video(sc["animation"], "animation", poster=poster))
            if sc["contact_sheet"]:
                parts.append(media.img(sc["contact_sheet"], "contact sheet"))
            parts.append("</div>")
        for cmp in sc["comparisons"]:
            parts.append(f'<h3 id="cmp-{sid[6:]}-{cmp["timestep"]}">volpipe vs pyvista, '
                         f't = {cmp["timestep"]}</h3><div class="side cmp">')
            parts.append(media.img(cmp["volpipe"]["image"], "volpipe"))
            for ref in cmp["references"]:
                parts.append(media.img(ref["image"], f"pyvista {ref['mapper']}"))
            parts.append("</div>")
            heat = [r for r in cmp["references"] if r["heatmap"] is not None]
            if heat:
                parts.append('<div class="side">' + "".join(
                    media.img(r["heatmap"], f"ΔE00 volpipe vs {r['mapper']}") for r in heat)
                    + "</div>")
            parts.append(_metrics_table(cmp))
            notes = [(r["mapper"], n) for r in cmp["references"] for n in r.get("notes", [])]
            if notes:  # how and why VTK's render differs (e.g. no mixing of several volumes)
                parts.append('<ul class="note vtk-notes">' + "".join(
                    f"<li>pyvista {_e(m)}: {_e(n)}</li>" for m, n in notes) + "</ul>")
        if sc["transfer_functions"]:
            parts.append('<h3>Transfer functions</h3><div class="side">' + "".join(
                media.img(t["figure"], f"{t['field']}") for t in sc["transfer_functions"])
                + "</div>")
        if sc["colormaps"]:
            parts.append("<h3>Colormaps</h3>")
            for cm in sc["colormaps"]:
                if cm["figure"] is not None:
                    parts.append(media.img(cm["figure"], cm["name"]))
                if cm["verifier"]:
                    rows = "".join(f'<tr><td class="l">{_e(k)}</td><td>{_fmt(v)}</td></tr>'
                                   for k, v in cm["verifier"].items())
                    parts.append(f'<table class="verifier"><thead><tr><th class="l">'
                                 f'{_e(cm["name"])}</th><th>value</th></tr></thead>'
                                 f"<tbody>{rows}</tbody></table>")
        parts.append("</section>")

    if manifest.get("sweeps"):
        parts.append('<section id="sweeps"><h2>Sweeps: speed against accuracy</h2>')
        for sw in manifest["sweeps"]:
            parts.append(f'<h3 id="sweep-{_e(sw["name"])}">{_e(sw["name"])}</h3>')
            if sw["figures"]:
                parts.append('<div class="side">' + "".join(
                    media.img(f["image"], f["caption"] or sw["name"]) for f in sw["figures"])
                    + "</div>")
            if sw["table"] is not None:
                parts.append(f"<pre>{_e(Path(sw['table']).read_text(encoding='utf-8'))}</pre>")
        parts.append("</section>")

    parts.append('<section id="timings"><h2>Timings</h2>')
    rows = _timings_rows(manifest)
    if rows:
        parts.append('<table><thead><tr><th class="l">scene</th><th>timestep</th>'
                     '<th>volpipe ms</th><th class="l">VTK mapper</th><th>VTK ms</th>'
                     f'<th>VTK / volpipe</th></tr></thead><tbody>{"".join(rows)}</tbody></table>'
                     '<p class="note">VTK: median of the timed renders after the first, an '
                     "explicit render_window.Render() each; volpipe: kernel time.</p>")
    else:
        parts.append('<p class="note">No timings recorded.</p>')
    if manifest["timings_plot"] is not None:
        parts.append(media.img(manifest["timings_plot"], "speed–accuracy"))
    parts.append("</section>")

    prov = "".join(f'<tr><td class="l">{_e(k)}</td><td class="l">{_e(v)}</td></tr>'
                   for k, v in provenance.items())
    parts.append(f'<section id="provenance"><h2>Provenance</h2><table><tbody>{prov}</tbody>'
                 "</table>")
    if cfg.get("text"):
        parts.append(f"<h3>Config</h3><pre>{_e(cfg['text'])}</pre>")
    parts.append("</section></body></html>\n")
    return "".join(parts)
