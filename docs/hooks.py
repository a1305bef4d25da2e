"""MkDocs hook: publish the figures and block diagrams the pages show from where they live
(``examples/figures/*.png``, ``diagrams/*.svg``), so the site needs no copies of them."""

from pathlib import Path

from mkdocs.structure.files import File

ROOT = Path(__file__).resolve().parents[1]
SHARED = [("examples/figures", "*.png"), ("diagrams", "*.svg")]


def on_files(files, config):
    for folder, pattern in SHARED:
        for path in sorted((ROOT / folder).glob(pattern)):
            files.append(File(str(path.relative_to(ROOT)), str(ROOT), config["site_dir"], config["use_directory_urls"]))
    return files
