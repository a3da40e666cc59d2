"""The browser check itself catches a broken image and a console error (so the demo's
rendering test can fail)."""

import pytest

from . import chromium_check


def test_broken_image_and_console_error_are_reported(tmp_path):
    if chromium_check.find_chromium() is None:
        pytest.skip("chromium is not installed; the browser check cannot run")
    page = tmp_path / "bad.html"
    page.write_text('<!DOCTYPE html><html><body><img src="missing.png">'
                    '<img src="data:image/png;base64,AAAA">'
                    '<script>console.error("boom")</script></body></html>')
    result = chromium_check.render(page, tmp_path / "bad.png")
    assert result["images"] == 2
    assert len(result["broken_images"]) == 2
    assert any("boom" in e for e in result["console_errors"])
