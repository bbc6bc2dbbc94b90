"""Errors beside their control, in words, all of them, in a real browser; the last good image stays."""

from __future__ import annotations

import json

from tests.browser.playground import field, wait_applied


def test_error_shows_beside_the_control_and_the_image_stays(page):
    page.select_option("#add-light-type", "spot")
    page.click("#add-light")
    wait_applied(page, "s.lights.length === 3")  # after the starting scene's point and spot
    src = page.get_attribute("#image", "src")
    field(page, "lights.2.cutoff_deg").locator("input[type=number]").fill("120")
    page.wait_for_function("() => document.querySelector('.field[data-loc=\"lights.2.cutoff_deg\"] .field-error').textContent.length > 0")
    assert "90" in field(page, "lights.2.cutoff_deg").locator(".field-error").inner_text()
    assert page.get_attribute("#image", "src") == src


def test_upload_errors_appear_at_the_upload_control(page, tmp_path):
    bad = tmp_path / "broken.obj"
    bad.write_text("this is not a mesh\nf 1 2 9\n")
    field(page, "mesh.asset").locator("input[type=file]").set_input_files(str(bad))
    error = field(page, "mesh.asset").locator(".field-error")
    page.wait_for_function("() => document.querySelector('.field[data-loc=\"mesh.asset\"] .field-error').textContent.length > 0")
    text = error.inner_text()
    assert "Traceback" not in text and "File \"" not in text
    assert page.inner_text("#error") == ""  # not under the image
    assert field(page, "mesh.asset").locator("input[type=file]").get_attribute("aria-invalid") == "true"


def test_a_two_field_error_goes_to_the_field_the_user_edited(page):
    field(page, "lights.0.attenuation.constant").locator("input").fill("0")  # c1 = c2 = c3 = 0
    page.wait_for_function("() => document.querySelector('.field[data-loc=\"lights.0.attenuation.constant\"] .field-error').textContent.length > 0")
    assert "divides by zero" in field(page, "lights.0.attenuation.constant").locator(".field-error").inner_text()
    assert field(page, "lights.0.attenuation.quadratic").locator(".field-error").inner_text() == ""


def test_every_error_is_listed_beside_its_control(page):
    scene = json.loads(page.input_value("#scene"))
    scene["material"]["shininess"] = -1
    scene["camera"]["fov_y_deg"] = 0
    page.fill("#scene", json.dumps(scene))
    page.wait_for_function("() => document.querySelector('.field[data-loc=\"camera.fov_y_deg\"] .field-error').textContent.length > 0")
    assert field(page, "material.shininess").locator(".field-error").inner_text() != ""
    assert "more)" not in page.inner_text("body")
    assert "2 errors" in page.inner_text("#error")
