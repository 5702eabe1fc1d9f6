"""The cycle and shaping reports' HTML page from their markdown (cmrobot.report.markdown_page)."""

from __future__ import annotations

import base64
import re

from cmrobot.report.markdown_page import markdown_page

MARKDOWN = """# Title <1>

Some **bold** text & more.

| config | boxes/h |
|---|---|
| A | **385** |
| D | 647 |

## Figures

![ignored](figures/x.png)
"""


def test_headings_paragraphs_tables_and_figures():
    png = b"\x89PNG fake bytes"
    page = markdown_page("a <title>", MARKDOWN, [("first & only", png)])
    assert "<title>a &lt;title&gt;</title>" in page
    assert "<h1>Title &lt;1&gt;</h1>" in page and "<h2>Figures</h2>" in page
    assert "<p>Some bold text &amp; more.</p>" in page
    rows = re.findall(r"<tr>(.*?)</tr>", page)
    assert rows == ["<th>config</th><th>boxes/h</th>", "<td>A</td><td>385</td>", "<td>D</td><td>647</td>"]
    assert "figures/x.png" not in page  # image lines are replaced by the embedded figures
    embedded = re.findall(r"src='data:image/png;base64,([^']+)'", page)
    assert [base64.b64decode(e) for e in embedded] == [png]
    assert "<figcaption>first &amp; only</figcaption>" in page
    assert page.endswith("</body></html>\n")
