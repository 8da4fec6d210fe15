"""Longitude-latitude map of the world for ``render_mode="rgb_array"`` / ``"human"``.

Sensor sites (triangles), estimated target positions coloured by ``log10 tr(P_pos)`` (hollow
when out of custody, where the scenario tracks custody), lines from each sensor to the target it
tasked in the last step (green: measured, red: failed), and the time (and the custody fraction,
where tracked). matplotlib is imported only when rendering.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from ssa_marl.physics.frames import eci_to_lon_lat_deg
from ssa_marl.scenario import Scenario
from ssa_marl.sim.state import StepEvents, WorldState

if TYPE_CHECKING:
    from matplotlib.colorbar import Colorbar


class Renderer:
    """Draws world states on one reused matplotlib figure (the ``plot`` extra): the map the
    environments' ``render()`` returns or shows.

    Args:
        scenario: the scenario whose worlds are drawn (its sites and name).
        human: show the figure in a window (``render_mode="human"``) instead of returning
            images (``"rgb_array"``, drawn off screen with matplotlib's Agg backend).
        size_in: the figure's ``(width, height)`` in inches.
        dpi: its dots per inch (an image is ``height * dpi`` by ``width * dpi`` pixels).

    Example:
        >>> import numpy as np
        >>> from ssa_marl.scenario import load_scenario
        >>> from ssa_marl.sim.world import initial_world
        >>> scenario = load_scenario("environment_encoding_study", {"targets.count": 4})
        >>> renderer = Renderer(scenario, size_in=(4.0, 2.0), dpi=20)
        >>> image = renderer.draw(initial_world(scenario, np.random.default_rng(0)), None)
        >>> image.shape, image.dtype
        ((40, 80, 3), dtype('uint8'))
        >>> renderer.close()
    """

    def __init__(self, scenario: Scenario, *, human: bool = False, size_in=(8.0, 4.5), dpi=100):
        import matplotlib

        if not human:
            matplotlib.use("Agg", force=False)
        import matplotlib.pyplot as plt

        self._plt = plt
        self.human = human
        self.scenario = scenario
        self.fig, self.ax = plt.subplots(figsize=size_in, dpi=dpi)
        self.sites = np.array([[s.lon_deg, s.lat_deg] for s in scenario.sensors.sites])
        self.sites[:, 0] = (self.sites[:, 0] + 180.0) % 360.0 - 180.0
        self._colorbar: Colorbar | None = None
        self.custody = scenario.custody_threshold_km2 is not None  # tracked: drawn and titled

    def draw(self, state: WorldState, events: StepEvents | None) -> np.ndarray | None:
        """Draw a world on the figure (replacing what was drawn before).

        Args:
            state: the world now (a single world).
            events: the last step's events (its taskings are drawn as lines from the sensors),
                or ``None`` after a reset.

        Returns:
            ``[H, W, 3]`` uint8 RGB image, or ``None`` when drawing for a human (the window
            is updated instead).
        """
        ax = self.ax
        ax.clear()
        cfg = state.config
        angle = cfg.earth.rotation_angle_rad(state.time_s)  # the Earth model's rotation
        lonlat = eci_to_lon_lat_deg(state.bank.x[:, :3], 0.0, angle)
        log_tr = np.log10(np.maximum(state.trace_pos_km2, 1e-12))
        in_custody = state.custody if self.custody else np.ones(len(log_tr), dtype=bool)
        scatter = ax.scatter(
            lonlat[in_custody, 0],
            lonlat[in_custody, 1],
            c=log_tr[in_custody],
            cmap="viridis",
            vmin=-1,
            vmax=8,
            s=14,
            label="target (estimate)",
        )
        if (~in_custody).any():
            ax.scatter(
                lonlat[~in_custody, 0],
                lonlat[~in_custody, 1],
                facecolors="none",
                edgecolors="0.5",
                s=14,
                label="out of custody",
            )
        ax.scatter(self.sites[:, 0], self.sites[:, 1], marker="^", c="k", s=60, label="sensor")
        if events is not None:
            # The tasked targets, at the estimate the sensors acted on (start of the step).
            for m in np.flatnonzero(events.active):
                n = events.assignment[m] - 1
                colour = "tab:red" if events.failed[m] else "tab:green"
                ax.plot(
                    [self.sites[m, 0], lonlat[n, 0]],
                    [self.sites[m, 1], lonlat[n, 1]],
                    color=colour,
                    lw=1.2,
                )
        if self._colorbar is None:
            self._colorbar = self.fig.colorbar(scatter, ax=ax, label="log10 tr(P_pos) [km^2]")
        ax.set_xlim(-180, 180)
        ax.set_ylim(-90, 90)
        ax.set_xlabel("longitude [deg]")
        ax.set_ylabel("latitude [deg]")
        custody = f"  custody {state.custody.mean():.2f}" if self.custody else ""
        ax.set_title(
            f"{self.scenario.name}  step {state.step}/{cfg.horizon_steps}  "
            f"t = {state.time_s:.0f} s{custody}"
        )
        ax.legend(loc="lower left", fontsize=7)
        ax.grid(alpha=0.3)
        self.fig.canvas.draw()
        if self.human:
            self._plt.pause(0.001)
            return None
        from matplotlib.backends.backend_agg import FigureCanvasAgg

        canvas = self.fig.canvas
        if not isinstance(canvas, FigureCanvasAgg):  # an image needs a raster (Agg) canvas
            raise RuntimeError(
                f"rgb_array rendering needs an Agg-based matplotlib canvas, got "
                f"{type(canvas).__name__}"
            )
        return np.asarray(canvas.buffer_rgba())[..., :3].copy()

    def close(self) -> None:
        """Close the figure (and its window, when drawing for a human)."""
        self._plt.close(self.fig)
