"""A held-out file's record (:mod:`pinocal.workflows.held_out`) in words, for the summary and the
report."""

from __future__ import annotations


def band_words(record: dict) -> str:
    """A session record in words: its errors, its band, and whether it was held out."""
    predicted = record.get("predicted")
    calibrated = record["calibrated"]
    use = "used for the choice" if record["used_for_choice"] else "held out"
    text = f"{record['file']} ({record['n_configurations']} configurations, {use}): "
    if "position_rms_mm" in calibrated:
        text += f"position {calibrated['position_rms_mm']:.3f} mm"
        if predicted:
            low, high = predicted["position_band_mm"]
            text += f" (predicted {predicted['position_rms_mm']:.3f}, {low:.3f}-{high:.3f} mm)"
        if "orientation_rms_mrad" in calibrated:
            text += f", orientation {calibrated['orientation_rms_mrad']:.3f} mrad"
            if predicted and "orientation_band_mrad" in predicted:
                low, high = predicted["orientation_band_mrad"]
                text += (
                    f" (predicted {predicted['orientation_rms_mrad']:.3f}, "
                    f"{low:.3f}-{high:.3f} mrad)"
                )
    elif "pixel_rms_px" in calibrated:
        text += f"reprojection {calibrated['pixel_rms_px']:.3f} px"
    return text
