"""The SPB drift monitor of a run (:mod:`ringdot.analysis.spb_drift`) for a site's RUPSOOK
beacons: each gets the robust band of its own symbol period (:meth:`Site.program_of`) and the
camera's exposure."""

from __future__ import annotations

from ringdot.analysis.spb_drift import SpbDriftMonitor, robust_spb_band
from ringdot.camera.model import CameraModel
from ringdot.site import Site


def drift_monitor(site: Site, camera: CameraModel) -> SpbDriftMonitor | None:
    """A monitor for the site's RUPSOOK beacons, or None when it has none."""
    bands = {
        b.id: robust_spb_band(site.program_of(b.id).timing.symbol_period_s, camera.exposure_s)
        for b in site.beacons
        if site.coding_of(b.id) == "rupsook"
    }
    return SpbDriftMonitor(bands) if bands else None
