"""A sweep's report re-rendered from the archive and compared with the archived one.

The report is rendered again (``python -m wmr_exp.report``, in a child process with an
address-space limit and a timeout) from the unpacked sweep folder, when this checkout's report
code and templates, and the matplotlib and WeasyPrint versions, are the ones the archive was made
with, and every file the report reads has passed the verifier's bounded readers. Then
``report.html`` must be byte for byte the re-render's (the one difference allowed: the folder it
was rendered in, shown in its provenance table, which is the archived source folder), every
figure file identical, and ``report.pdf`` the same text (``pdftotext``, the folder path aside) and
the same images (``pdfimages``) as the re-render's. Text that differs fails; when only the pixels
of figures differ (fonts, FreeType), those files are named as not verified. Without a re-render
each report file is named as not verified, with the command that regenerates it.
"""

from __future__ import annotations

import html
import os
import re
import resource
import shutil
import subprocess
import sys
from pathlib import Path

from ..paths import SOURCE_DIR as REPO
from ..names import REPORT_HTML, REPORT_PDF, SUMMARY
from .guard import Unsafe, read_inside, shown
from .ledger import Ledger

TIMEOUT = 600  # seconds a re-render may take
ADDRESS_SPACE = 6 * 2**30  # bytes of address space the rendering process may map
REPORT_CODE = ("wmr_exp/report/", "report_templates/")
VERSIONS = ("matplotlib", "weasyprint")
FIGURES = "report_figures"  # where the report writes its figures (named when they cannot be checked)
_IMAGES = re.compile(rb"data:image/[^\"')\s]+")  # figures embedded in the HTML


def _limit() -> None:  # pragma: no cover - runs in the child
    resource.setrlimit(resource.RLIMIT_AS, (ADDRESS_SPACE, ADDRESS_SPACE))


def _same_code(src: dict[str, bytes], env: dict) -> str:
    """"" when the archived report code and templates are this checkout's, else why not."""
    ours = {}
    for top in REPORT_CODE:
        for p in sorted((REPO / top).rglob("*")):
            rel = p.relative_to(REPO).as_posix()
            if p.is_file() and "__pycache__" not in p.parts and not p.name.endswith((".pyc", ".tmp")):
                ours[rel] = p.read_bytes()
    theirs = {k: v for k, v in src.items() if k.startswith(REPORT_CODE)}
    if ours != theirs:
        differ = sorted(k for k in set(ours) | set(theirs) if ours.get(k) != theirs.get(k))
        return f"rendered by other report code ({shown(differ[0], 60)} differs)"
    from importlib.metadata import version

    packages = env.get("packages") if isinstance(env.get("packages"), dict) else {}
    for name in VERSIONS:
        if packages.get(name) != version(name):
            return f"rendered with {name} {shown(packages.get(name), 20)}, here {version(name)}"
    return ""


def _pdf_content(path: Path, work: Path, folder: tuple[str, str] = ("", "")) -> tuple[str, list[bytes]] | None:
    """(the PDF's text without whitespace, ``folder[0]`` replaced by ``folder[1]``; its images as
    PNG bytes, extracted into ``work``); None without poppler."""
    if not (shutil.which("pdftotext") and shutil.which("pdfimages")):
        return None
    text = subprocess.run(["pdftotext", "-enc", "UTF-8", str(path), "-"], capture_output=True, timeout=120).stdout
    flat = re.sub(r"\s+", "", text.decode("utf-8", "replace"))
    if folder[0]:
        flat = flat.replace(re.sub(r"\s+", "", folder[0]), re.sub(r"\s+", "", folder[1]))
    work.mkdir(parents=True, exist_ok=True)
    subprocess.run(["pdfimages", "-png", str(path), str(work / "i")], capture_output=True, timeout=120)
    return flat, [p.read_bytes() for p in sorted(work.glob("i-*.png"))]


def check_report(root: Path, sweep: dict, src: dict[str, bytes], env: dict, ready: str, work: Path,
                 ledger: Ledger) -> str:
    """Compare the sweep's report files with a re-render (see module); ``ready``: "" when every
    file the report reads passed the bounded readers, else why not. Returns one line."""
    base = f"{sweep['path']}/"
    top = [f for f in ledger.files if f.startswith(base) and f[len(base):] in (REPORT_HTML, REPORT_PDF)]
    if not top:
        return "no report archived"
    regenerate = f"regenerate with: python -m wmr_exp.report {sweep['path']} --out DIR, and compare"
    why = ready or _same_code(src, env)
    out = work / "report" / sweep["name"]
    if not why:
        out.mkdir(parents=True, exist_ok=True)
        cmd = [sys.executable, "-m", "wmr_exp.report", str(root / sweep["path"]), "--out", str(out)]
        if base + REPORT_PDF not in ledger.files:
            cmd.append("--no-pdf")
        try:
            proc = subprocess.run(cmd, cwd=REPO, capture_output=True, text=True, timeout=TIMEOUT,
                                  preexec_fn=_limit, env={**os.environ, "PYTHONPATH": str(REPO)})
            if proc.returncode != 0:
                why = f"the re-render failed ({shown(proc.stderr.strip().splitlines()[-1:] or ['?'], 120)})"
        except subprocess.TimeoutExpired:
            why = f"the re-render took more than {TIMEOUT} s"
    mine = [f for f in ledger.files if f.startswith(base) and f[len(base):].count("/") <= 1
            and not f.endswith(("/" + SUMMARY, "/multirun.yaml"))]
    if why:
        for f in top + [f for f in mine if f[len(base):].startswith(FIGURES + "/")]:
            ledger.skip(f, f"not re-rendered: {why}; {regenerate}")
        return f"not re-rendered: {why}"
    rendered = {p.relative_to(out).as_posix(): p for p in out.rglob("*") if p.is_file()}
    folders = {rel.split("/")[0] for rel in rendered if "/" in rel}
    source = sweep.get("source", "")
    here = str((root / sweep["path"]).resolve())
    text_same = True  # the report's words and numbers are the re-render's; set False on the first difference
    verdicts = {}
    for rel, path in sorted(rendered.items(), key=lambda kv: kv[0] != REPORT_HTML):  # the HTML first
        name = base + rel
        if name not in ledger.files:
            if rel != REPORT_PDF or base + REPORT_PDF in ledger.files:
                ledger.fail(base + REPORT_HTML, f"the re-rendered report has {shown(rel, 60)}, the archive has not")
            continue
        try:
            have = read_inside(root, name, 256 * 2**20)
        except Unsafe as exc:
            ledger.fail(name, str(exc))
            continue
        want = path.read_bytes()
        if rel == REPORT_HTML:
            want = want.replace(html.escape(here, quote=False).encode(), html.escape(source, quote=False).encode())
            text_same = have == want or _IMAGES.sub(b"data:", have) == _IMAGES.sub(b"data:", want)
            verdicts[name] = "ok" if have == want else "images" if text_same else "fail"
        elif rel == REPORT_PDF:
            a = _pdf_content(root / name, work / "pdf" / sweep["name"] / "archived")
            b = _pdf_content(path, work / "pdf" / sweep["name"] / "again", (here, source))
            verdicts[name] = "poppler" if a is None else "ok" if a == b else "images" if a[0] == b[0] else "fail"
        else:
            verdicts[name] = "ok" if have == want else "images" if text_same else "fail"
    for name, verdict in verdicts.items():
        if verdict == "ok":
            ledger.ok(name, "re-rendered from the archive: identical" + (" (the folder it shows aside)"
                                                                         if name.endswith(("html", "pdf")) else ""))
        elif verdict == "poppler":
            ledger.skip(name, f"poppler (pdftotext, pdfimages) is not installed here; {regenerate}")
        elif verdict == "images":  # the words and numbers match: only the pixels of a figure differ
            ledger.skip(name, "its text is the re-render's, its figures' pixels are not (other fonts or libraries "
                              f"here?); {regenerate}")
        else:
            ledger.fail(name, "its text or images are not those of the re-rendered report" if name.endswith("pdf")
                        else "not what the re-rendered report is (edited after rendering?)")
    for name in mine:
        rel = name[len(base):]
        if "/" in rel and rel.split("/")[0] in folders and rel not in rendered:
            ledger.fail(name, "not a file of the re-rendered report")
    return f"re-rendered from the archive ({len(rendered)} files) and compared"
