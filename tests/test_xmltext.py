"""XML attribute values written by tripart read back as they were (any text), and the
writers' imports stay light (no urllib/http/ssl at the start of every command)."""

import subprocess
import sys
import xml.etree.ElementTree as ET

from hypothesis import given
from hypothesis import strategies as st

from tripart.io.xmltext import quoteattr

# characters XML 1.0 allows (no other control characters, no surrogates)
XML_TEXT = st.text(
    st.characters(blacklist_categories=("Cs",), min_codepoint=32) | st.sampled_from("\t\n\r")
)


@given(XML_TEXT)
def test_an_attribute_reads_back_as_written(value):
    assert ET.fromstring(f"<a n={quoteattr(value)}/>").get("n") == value


def test_quotes_and_markup():
    for value in ['a"b', "a'b", "<&>", "tab\there", "two\nlines", "", "x\r\ny"]:
        assert ET.fromstring(f"<a n={quoteattr(value)}/>").get("n") == value


def test_the_cli_and_writers_import_no_network_modules():
    code = ("import sys, tripart.cli.refine, tripart.io.vtu, tripart.io.xdmf, tripart.io.pieces; "
            "print(sorted(m for m in ('urllib.request', 'http.client', 'ssl') if m in sys.modules))")  # fmt: skip
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"
