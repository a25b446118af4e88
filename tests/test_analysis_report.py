"""``sailnav analyze``: the report runs, states the key results and writes LaTeX."""

from sailnav.analysis.cli import analyze_main


def test_analyze_writes_markdown_and_latex(tmp_path, capsys):
    md, tex = tmp_path / "report.md", tmp_path / "report.tex"
    assert analyze_main(["--output", str(md), "--latex", str(tex)]) == 0
    text = md.read_text()
    for needle in (
        r"k_{\phi}^{2} k_{\psi}^{2} k_{x}^{2} k_{y}^{2} \cos^{2}{\left(\phi \right)}",
        "Equal to the paper's",
        r"\det M = 34518323192855290000",
        "| $[f_1 \\dots f_8]$ (inputs and first-order brackets) | 6 |",
        "| $[f_1 \\dots f_8]$ + all depth-two brackets | 8 |",
        "these are the paper's four conditions: yes",
        "Residual at the nodes: rms",
    ):
        assert needle in text, needle
    assert "NO" not in text.split("## Conclusions")[0].replace("NOT", "")
    latex = tex.read_text()
    assert latex.startswith("\\documentclass") and latex.rstrip().endswith("\\end{document}")
    assert latex.count("\\begin{equation*}") == latex.count("\\end{equation*}")


def test_analyze_bad_boat(tmp_path, capsys):
    assert analyze_main(["--boat", str(tmp_path / "missing.toml")]) == 2
    assert "error" in capsys.readouterr().err
