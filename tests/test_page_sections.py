"""Generated sections of a shared Markdown page (whitted.core.files.write_section)."""

import pytest

from whitted.core.files import section_markers, write_section


def test_sections_are_replaced_in_place_and_the_rest_is_kept(tmp_path):
    page = tmp_path / "docs" / "performance.md"
    write_section(page, "trade", "## Trade\n\nfirst", title="Performance")
    write_section(page, "peer", "## Peer\n\nsecond")
    page.write_text(page.read_text().replace("# Performance\n", "# Performance\n\nHand-written intro.\n"))
    write_section(page, "trade", "## Trade\n\nrewritten")
    text = page.read_text()
    assert text.startswith("# Performance\n\nHand-written intro.\n")
    assert "rewritten" in text and "first" not in text and "second" in text
    assert text.index("## Trade") < text.index("## Peer")  # a rewritten section keeps its place
    assert text.count(section_markers("trade")[0]) == 1


def test_a_broken_section_is_refused_and_the_page_left_alone(tmp_path):
    page = tmp_path / "page.md"
    page.write_text(f"intro\n{section_markers('peer')[0]}\nhalf a section\n")
    with pytest.raises(ValueError, match="markers of section 'peer'"):
        write_section(page, "peer", "new")
    assert page.read_text() == f"intro\n{section_markers('peer')[0]}\nhalf a section\n"
