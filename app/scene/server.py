"""The viser scene: lifecycle (started and stopped by the app's lifespan), GUI and drawing.

**One shared scene, on purpose.** Every browser tab connected to the scene sees and drives
the same robot, target, branch and playback (viser's GUI and scene are broadcast to all
clients); only the camera is per tab. This is what a class projector and a student's laptop,
or the dashboard's embedded scene and a separate tab, want: the dashboard can ask the scene
to replay a run (``POST /api/scene/playback``) and everyone watching sees it. The state is a
single :class:`~app.scene.state.SceneState` behind a lock, because viser runs callbacks in a
thread pool.

Data flow: GUI/gizmo callbacks -> ``SceneState`` (ur5core numerics) -> ``SceneView`` ->
:class:`~app.scene.render.RobotDrawing` and the panels. Runs go through the same run service
as ``POST /api/runs`` (stored, listed in the dashboard).
"""

from __future__ import annotations

import logging
import socket
import threading
import time
from typing import Any

import numpy as np
from numpy.typing import NDArray

import ur5core
from ur5core.singularity import velocity_ellipsoid

from ..api._convert import pose_from_position_quaternion, quaternion_wxyz
from .playback import Clip, PlaybackError, clip_from_run
from .render import DESIRED_COLOR, LEVEL_COLORS, RobotDrawing
from .state import Level, SceneState, SceneView

__all__ = ["SceneServer", "free_port"]

log = logging.getLogger("ur5studio.scene")

SPEEDS = ("0.25x", "0.5x", "1x", "2x", "4x")
PLAYBACK_HZ = 30.0
MIN_BAR = 8.0  # [%] shortest singularity bar: a red sliver, never an empty bar
_LEVEL_WORD = {Level.OK: "ok", Level.CAUTION: "**caution**", Level.DANGER: "**SINGULAR**"}
_LEVEL_BAR = {Level.OK: "green", Level.CAUTION: "orange", Level.DANGER: "red"}
_FACTOR_TEXT = {
    "shoulder": "shoulder (wrist centre off the shoulder plane)",
    "elbow": "elbow (arm triangle height)",
    "wrist": "wrist (axes 4 and 6 apart)",
}


def free_port(host: str = "127.0.0.1") -> int:
    """A TCP port that is free right now on ``host``."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind((host, 0))
        return int(s.getsockname()[1])


def branch_labels() -> list[str]:
    """The eight branch labels of ``ur5core.ik.BRANCH_LABELS``, slot k = branch k."""
    from ur5core.ik import BRANCH_LABELS

    return [f"{b.index}: {b.text}" for b in BRANCH_LABELS]


class SceneServer:
    """Owns one ``viser.ViserServer``; ``port=0`` picks a free port (see ``.port``).

    Args:
        host, port: where viser listens.
        runs: the app's run service (``submit``, ``get``, ``data``) or None (no Runs panel
            actions: the scene still works for kinematics).
    """

    def __init__(self, host: str = "127.0.0.1", port: int = 8080, runs: Any = None) -> None:
        self.host = host
        self.port = port if port != 0 else free_port(host)
        self.runs = runs
        self.server: Any = None
        self.robot = ur5core.UR5()
        self.state: SceneState | None = None
        self._lock = threading.RLock()
        self._syncing = False
        self._stop = threading.Event()
        self._threads: list[threading.Thread] = []
        self.clip: Clip | None = None
        self.playing = False
        self.play_time = 0.0
        self.mode = "interactive"  # or "playback"
        self.updates = 0  # drag/slider updates rendered (for tests and the API)

    # -- lifecycle -------------------------------------------------------------------------

    def start(self) -> None:
        import viser

        from .model import load_geometry

        self.server = viser.ViserServer(
            host=self.host, port=self.port, label="UR5 Studio scene", verbose=False
        )
        self.port = self.server.get_port()
        srv = self.server
        srv.scene.set_up_direction("+z")
        srv.initial_camera.position = (0.5, -1.1, 0.7)
        srv.initial_camera.look_at = (-0.15, 0.0, 0.3)
        srv.gui.configure_theme(
            control_layout="floating", control_width="medium", show_share_button=False
        )
        srv.scene.add_grid(
            "/ground",
            width=2.0,
            height=2.0,
            cell_size=0.1,
            section_size=0.5,
            cell_color=(215, 218, 222),
            section_color=(160, 165, 172),
            shadow_opacity=0.2,
        )
        srv.scene.add_frame("/base_frame", axes_length=0.15, axes_radius=0.006)
        try:
            self.state = SceneState(self.robot)
            self.drawing = RobotDrawing(srv, load_geometry())
            self._build_target()
            self._build_overlays()
            self._build_gui()
            self._render(self.state.view, move_target=True)
        except Exception:  # a broken scene must not take the API down with it
            log.exception("the 3D scene could not be built; serving an empty scene")
            self.state = None
            return
        t = threading.Thread(target=self._playback_loop, name="scene-playback", daemon=True)
        t.start()
        self._threads.append(t)

    def stop(self) -> None:
        self._stop.set()
        for t in self._threads:
            t.join(timeout=2.0)
        self._threads.clear()
        if self.server is not None:
            self.server.stop()
            self.server = None

    # -- public API (for app/api/scene.py) ------------------------------------------------

    def snapshot(self) -> dict[str, Any]:
        """The shared scene's state, JSON-ready."""
        with self._lock:
            view = self.state.view.to_dict() if self.state else None
            clip = self.clip
            return {
                "mode": self.mode,
                "view": view,
                "updates": self.updates,
                "clients": len(self.server.get_clients()) if self.server else 0,
                "playback": None
                if clip is None
                else {
                    "run_id": clip.run_id,
                    "title": clip.title,
                    "duration": clip.duration,
                    "time": self.play_time,
                    "playing": self.playing,
                },
            }

    def play_run(self, run_id: str) -> dict[str, Any]:
        """Load stored run ``run_id`` for playback and start playing (raises PlaybackError)."""
        if self.runs is None:
            raise PlaybackError("the scene has no run service")
        clip = clip_from_run(run_id, self.runs.get(run_id), self.runs.data(run_id), self.robot)
        with self._lock:
            self._load_clip(clip)
            self.playing = True
            self._sync_playback_gui()
            self._lock_sliders()
        return self.snapshot()

    # -- interactive gestures --------------------------------------------------------------

    def set_target(self, T: NDArray[np.float64], *, move_gizmo: bool = True) -> SceneView:
        """Target ``T_base_target`` (4, 4); the gizmo's own drags pass ``move_gizmo=False``."""
        with self._lock:
            self._leave_playback()
            view = self.state.set_target(T)  # type: ignore[union-attr]
            self._render(view, move_target=move_gizmo)
            return view

    def set_joints(self, q: NDArray[np.float64]) -> SceneView:
        with self._lock:
            self._leave_playback()
            view = self.state.set_joints(q)  # type: ignore[union-attr]
            self._render(view, move_target=True)
            return view

    def set_branch(self, k: int) -> bool:
        with self._lock:
            self._leave_playback()
            ok = self.state.set_branch(k)  # type: ignore[union-attr]
            self._render(self.state.view, move_target=False)  # type: ignore[union-attr]
            return ok

    # -- building --------------------------------------------------------------------------

    def _build_target(self) -> None:
        scene = self.server.scene
        self.gizmo = scene.add_transform_controls(
            "/target", scale=0.2, line_width=3.0, depth_test=False, opacity=0.9
        )
        self.unreachable_mark = scene.add_icosphere(
            "/target/unreachable", radius=0.035, color=(230, 30, 30), opacity=0.85, visible=False
        )
        self.unreachable_label = scene.add_label(
            "/target/unreachable_label", "unreachable", position=(0.0, 0.0, 0.06), visible=False
        )

        @self.gizmo.on_update
        def _(_event: Any) -> None:
            if self._syncing:
                return
            T = pose_from_position_quaternion(self.gizmo.position, self.gizmo.wxyz)
            self.set_target(T, move_gizmo=False)

    def _build_overlays(self) -> None:
        scene = self.server.scene
        d4 = float(self.robot.params.d[3])
        # The wrist centre (DH origin 5) meets the shoulder singularity on the cylinder of
        # radius d4 about joint 1's axis: c2 a2 + c23 a3 + s234 d5 is its in-plane offset.
        self.locus = scene.add_cylinder(
            "/overlays/shoulder_locus",
            radius=d4,
            height=1.2,
            color=LEVEL_COLORS[Level.CAUTION],
            opacity=0.12,
            position=(0.0, 0.0, 0.6),  # viser cylinders run along their z: joint 1's axis
            side="double",
            cast_shadow=False,
            receive_shadow=False,
            visible=False,
        )
        self.wrist_centre = scene.add_icosphere(
            "/overlays/wrist_centre", radius=0.018, color=(40, 40, 40), visible=False
        )
        self.ellipsoid = scene.add_icosphere(
            "/overlays/manipulability",
            radius=1.0,
            color=(150, 90, 220),
            opacity=0.3,
            subdivisions=3,
            cast_shadow=False,
            receive_shadow=False,
            visible=False,
        )
        self.trail = None
        self.target_point = scene.add_icosphere(
            "/playback/target_point", radius=0.02, color=(230, 60, 160), visible=False
        )

    def _build_gui(self) -> None:
        gui = self.server.gui
        gui.add_markdown("**UR5 Studio** — drag the gizmo, pick a branch, watch singularities.")
        with gui.add_folder("Inverse kinematics"):
            self.ik_status = gui.add_markdown("")
            self.labels = branch_labels()
            self.branch_dd = gui.add_dropdown("Branch", self.labels, initial_value=self.labels[0])
            self.ghost_cb = gui.add_checkbox("Show other branches", True)
        with gui.add_folder("Joints [deg]"):
            self.sliders = [
                gui.add_slider(f"q{i + 1}", min=-360.0, max=360.0, step=0.1, initial_value=0.0)
                for i in range(6)
            ]
            home = gui.add_button("Home pose", icon=None)
        with gui.add_folder("Singularity"):
            self.sing_md = gui.add_markdown("")
            self.factor_md = {}
            self.factor_bar = {}
            for name in ("shoulder", "elbow", "wrist"):
                self.factor_md[name] = gui.add_markdown("")
                self.factor_bar[name] = gui.add_progress_bar(100.0, color="green")
            self.ellipsoid_cb = gui.add_checkbox("Manipulability ellipsoid", False)
            self.locus_cb = gui.add_checkbox("Shoulder-singular locus", False)
        self._build_runs_gui()

        @self.branch_dd.on_update
        def _(_e: Any) -> None:
            if self._syncing:
                return
            k = int(str(self.branch_dd.value).split(":", 1)[0])  # labels read "k: text"
            if not self.set_branch(k):
                with self._lock:
                    self._sync_branch_dropdown(self.state.view)  # type: ignore[union-attr]

        @self.ghost_cb.on_update
        def _(_e: Any) -> None:
            with self._lock:
                self.drawing.ghosts_visible = bool(self.ghost_cb.value)
                self._render(self.state.view, move_target=False)  # type: ignore[union-attr]

        def on_slider(_e: Any) -> None:
            if self._syncing:
                return
            self.set_joints(np.radians([s.value for s in self.sliders]))

        for s in self.sliders:
            s.on_update(on_slider)

        @home.on_click
        def _(_e: Any) -> None:
            from .state import HOME

            self.set_joints(HOME)

        def on_overlay(_e: Any) -> None:
            with self._lock:
                self._render(self.state.view, move_target=False)  # type: ignore[union-attr]

        self.ellipsoid_cb.on_update(on_overlay)
        self.locus_cb.on_update(on_overlay)

    def _build_runs_gui(self) -> None:
        gui = self.server.gui
        self.controllers = _catalog()
        with gui.add_folder("Runs", expand_by_default=False):
            if not self.controllers or self.runs is None:
                gui.add_markdown("_Run service not available._")
            self.ctrl_labels = [c[0] for c in self.controllers] or ["(none)"]
            self.ctrl_dd = gui.add_dropdown("Controller", self.ctrl_labels)
            self.law_md = gui.add_markdown("")
            self.param_folder = gui.add_folder("Parameters")
            self.param_inputs: dict[str, Any] = {}
            self.duration = gui.add_number("Duration [s]", 5.0, min=0.1, max=60.0, step=0.5)
            self.run_btn = gui.add_button("Run", disabled=self.runs is None)
            self.progress = gui.add_progress_bar(0.0, visible=False, animated=True)
            self.run_md = gui.add_markdown("")
            self.run_id_txt = gui.add_text("Run id", "")
            load_btn = gui.add_button("Load run")
        with gui.add_folder("Playback", expand_by_default=False) as self.pb_folder:
            self.pb_md = gui.add_markdown("_No run loaded._")
            self.play_btn = gui.add_button("Play / pause", disabled=True)
            self.time_slider = gui.add_slider(
                "Time [s]", min=0.0, max=1.0, step=0.01, initial_value=0.0, disabled=True
            )
            self.speed_dd = gui.add_dropdown("Speed", SPEEDS, initial_value="1x")
            self.loop_cb = gui.add_checkbox("Loop", True)
            back_btn = gui.add_button("Back to interactive", disabled=False)
        self._show_params()

        @self.ctrl_dd.on_update
        def _(_e: Any) -> None:
            self._show_params()

        @self.run_btn.on_click
        def _(_e: Any) -> None:
            self._submit_run()

        @load_btn.on_click
        def _(event: Any) -> None:
            rid = self.run_id_txt.value.strip()
            try:
                self.play_run(rid)
            except PlaybackError as exc:
                self.run_md.content = f"⚠️ {exc}"

        @self.play_btn.on_click
        def _(_e: Any) -> None:
            with self._lock:
                if self.clip is None:
                    return
                if not self.playing and self.play_time >= self.clip.t[-1]:
                    self.play_time = float(self.clip.t[0])
                self.playing = not self.playing
                if self.mode != "playback":
                    self._load_clip(self.clip)
                self._lock_sliders()

        @self.time_slider.on_update
        def _(_e: Any) -> None:
            if self._syncing or self.clip is None:
                return
            with self._lock:
                if self.mode != "playback":
                    self._load_clip(self.clip)
                self.play_time = float(self.time_slider.value)
                self._draw_playback()

        @back_btn.on_click
        def _(_e: Any) -> None:
            with self._lock:
                self._leave_playback()
                self._render(self.state.view, move_target=True)  # type: ignore[union-attr]

    # -- runs ------------------------------------------------------------------------------

    def _selected_controller(self) -> Any:
        if not self.controllers:
            return None
        return self.controllers[self.ctrl_labels.index(self.ctrl_dd.value)][1]

    def _show_params(self) -> None:
        info = self._selected_controller()
        for h in self.param_inputs.values():
            h.remove()
        self.param_inputs = {}
        if info is None:
            return
        # viser's markdown has no TeX: the law is shown as its LaTeX source.
        self.law_md.content = (
            f"**{info.title}** (report §{info.section}, id `{info.id}`)  \n`{info.law}`"
        )
        with self.param_folder:
            for p in info.params:
                if p.kind not in ("float", "int", "scalar") or p.default is None:
                    continue
                try:
                    default = float(p.default)
                except (TypeError, ValueError):
                    continue
                unit = getattr(p, "unit", "") or ""
                self.param_inputs[p.name] = self.server.gui.add_number(
                    f"{p.name} [{unit}]" if unit else p.name,
                    default,
                    min=p.minimum,
                    max=p.maximum,
                    hint=getattr(p, "description", None) or None,
                )

    def _submit_run(self) -> None:
        info = self._selected_controller()
        if info is None or self.runs is None:
            return
        request = {
            "controller": info.id,
            "params": {k: float(h.value) for k, h in self.param_inputs.items()},
            "duration": float(self.duration.value),
        }
        try:
            record = self.runs.submit(request)
        except Exception as exc:  # noqa: BLE001 - shown to the user, the scene keeps running
            self.run_md.content = f"⚠️ {exc}"
            return
        rid = str(record["id"])
        self.run_id_txt.value = rid
        self.run_md.content = f"Run `{rid}` queued."
        self.progress.value = 0.0
        self.progress.visible = True
        t = threading.Thread(target=self._follow_run, args=(rid,), daemon=True)
        t.start()
        self._threads.append(t)

    def _follow_run(self, rid: str) -> None:
        """Poll the run service until ``rid`` finishes, then play it."""
        while not self._stop.is_set():
            rec = self.runs.get(rid)
            status = (rec or {}).get("status", "unknown")
            self.progress.value = 100.0 * float((rec or {}).get("progress") or 0.0)
            if status in ("queued", "running", "pending"):
                self.run_md.content = f"Run `{rid}`: {status}."
                self._stop.wait(0.25)
                continue
            self.progress.visible = False
            try:
                self.play_run(rid)
                self.run_md.content = f"Run `{rid}`: {status}; playing."
            except PlaybackError as exc:
                self.run_md.content = f"⚠️ {exc}"
            return

    # -- playback --------------------------------------------------------------------------

    def _load_clip(self, clip: Clip) -> None:
        self.clip = clip
        self.mode = "playback"
        self.play_time = float(clip.t[0])
        self.gizmo.visible = False
        self.unreachable_mark.visible = False
        self.unreachable_label.visible = False
        if self.trail is not None:
            self.trail.remove()
        pts = clip.trail[:: max(1, len(clip.trail) // 400)]
        self.trail = self.server.scene.add_spline_catmull_rom(
            "/playback/trail", pts, color=(230, 90, 40), thickness=3.0, thickness_units="screen"
        )
        self._syncing = True
        try:
            self.time_slider.max = float(clip.t[-1]) if clip.duration > 0 else 0.01
            self.time_slider.min = float(clip.t[0])
            self.time_slider.disabled = False
            self.play_btn.disabled = False
        finally:
            self._syncing = False
        self.pb_md.content = f"Run `{clip.run_id}` ({clip.title}), {clip.duration:.2f} s; " + (
            "ghost: desired pose." if clip.q_desired is not None else "no desired pose."
        )
        # The IK panel's target and branch count are the interactive robot's: say what is shown.
        self.ik_status.content = (
            f"**Playing run `{clip.run_id}`** ({clip.title}): see *Playback* below. "
            "Pause to take over with the joint sliders, or press *Back to interactive*."
        )
        self._draw_playback()

    def _leave_playback(self) -> None:
        if self.mode != "playback":
            return
        self.mode = "interactive"
        self.playing = False
        self._lock_sliders()
        self.gizmo.visible = True
        self.target_point.visible = False
        if self.trail is not None:
            self.trail.remove()
            self.trail = None

    def _lock_sliders(self) -> None:
        """The joint sliders follow a playing run and cannot be typed into (the replay would
        overwrite the box 30 times a second); paused, they show the replayed pose and touching
        one takes over from there."""
        locked = self.mode == "playback" and self.playing
        for slider in self.sliders:
            if slider.disabled != locked:
                slider.disabled = locked

    def _sync_playback_gui(self) -> None:
        self._syncing = True
        try:
            self.time_slider.value = round(self.play_time, 2)
        finally:
            self._syncing = False

    def _draw_playback(self) -> None:
        clip = self.clip
        assert clip is not None
        q, q_des, target = clip.sample(self.play_time)
        frames = self.robot.frames(q)
        self.drawing.pose_solid(frames)
        was, self._syncing = self._syncing, True
        try:  # the sliders show the replayed robot; touching one takes over from there
            for slider, v in zip(self.sliders, np.degrees(q), strict=True):
                slider.value = round(float(v), 1)
        finally:
            self._syncing = was
        sing = self.robot.singularity(q)
        levels = self.state.levels(sing)  # type: ignore[union-attr]
        self.drawing.tint_links(levels.frame_levels())
        if q_des is not None:
            self.drawing.pose_ghosts(
                self.robot.frames(q_des)[None], np.array([DESIRED_COLOR], dtype=np.uint8)
            )
        else:
            self.drawing.pose_ghosts(np.empty((0, 7, 4, 4)))
        if target is not None:
            self.target_point.position = target
            self.target_point.visible = True
        self._panel_singularity(sing, levels)
        self._overlays(frames, q)

    def _playback_loop(self) -> None:
        period = 1.0 / PLAYBACK_HZ
        last = time.monotonic()
        while not self._stop.wait(period):
            now = time.monotonic()
            dt, last = now - last, now
            with self._lock:
                clip = self.clip
                if not self.playing or clip is None or self.mode != "playback":
                    continue
                speed = float(self.speed_dd.value.rstrip("x"))
                self.play_time += dt * speed
                if self.play_time > clip.t[-1]:
                    if self.loop_cb.value:
                        self.play_time = float(clip.t[0])
                    else:
                        self.play_time = float(clip.t[-1])
                        self.playing = False
                        self._lock_sliders()
                try:
                    with self.server.atomic():
                        self._draw_playback()
                        self._sync_playback_gui()
                except Exception:  # the loop must survive a client hiccup
                    log.exception("scene playback frame failed")

    # -- rendering -------------------------------------------------------------------------

    def _render(self, view: SceneView, *, move_target: bool) -> None:
        """Send ``view`` to every client (one atomic batch of scene messages)."""
        self.updates += 1
        with self.server.atomic():
            ghost_q = view.solutions[list(view.ghosts)] if view.ghosts else np.empty((0, 6))
            ghost_frames = self.robot.frames(ghost_q) if len(ghost_q) else np.empty((0, 7, 4, 4))
            self.drawing.show(view, ghost_frames)
            self.unreachable_mark.visible = not view.reachable
            self.unreachable_label.visible = not view.reachable
            self._syncing = True
            try:
                if move_target:
                    self.gizmo.position = view.target[:3, 3]
                    self.gizmo.wxyz = quaternion_wxyz(view.target)
                for s, v in zip(self.sliders, np.degrees(view.q), strict=True):
                    s.value = round(float(v), 1)
                self._sync_branch_dropdown(view)
            finally:
                self._syncing = False
            self._panel_ik(view)
            self._panel_singularity(view.singularity, view.levels)
            self._overlays(view.frames, view.q)

    def _sync_branch_dropdown(self, view: SceneView) -> None:
        from ur5core.ik import BRANCH_LABELS

        labels = [
            f"{b.index}: {b.text}" + ("" if view.valid[b.index] else " (unreachable)")
            for b in BRANCH_LABELS
        ]
        was = self._syncing
        self._syncing = True
        try:
            if labels != self.labels:
                self.labels = labels
                self.branch_dd.options = labels
            self.branch_dd.value = labels[view.branch]
        finally:
            self._syncing = was

    def _panel_ik(self, view: SceneView) -> None:
        p = view.target[:3, 3]
        n = int(view.valid.sum()) if view.reachable else 0
        if not view.reachable:
            head = "**Target unreachable**: the robot keeps its last valid pose."
        elif view.fallback_from is not None:
            head = (
                f"Branch {view.fallback_from} stopped reaching: "
                f"moved to the nearest, branch {view.branch}."
            )
        else:
            head = f"Reachable on **{n} of 8** branches."
        self.ik_status.content = f"{head}  \nTarget [m]: x {p[0]:.3f}, y {p[1]:.3f}, z {p[2]:.3f}"

    def _panel_singularity(self, sing: Any, levels: Any) -> None:
        """det J, manipulability, and per factor its distance and a bar coloured by level."""
        det = float(sing.det) + 0.0  # + 0.0: no "-0.00e+00" at a singularity
        if abs(det) < 5e-15:
            det = 0.0
        self.sing_md.content = (
            f"det J = **{det:+.2e}** m³  \nmanipulability = **{float(sing.manipulability):.4f}**"
        )
        for name, lvl in levels.items():
            d = float(getattr(sing, name))
            caution = getattr(self.state.thresholds, name)[1]  # type: ignore[union-attr]
            shown = f"{np.degrees(d):+.1f}°" if name == "wrist" else f"{d:+.3f} m"
            text = f"{_FACTOR_TEXT[name]}: {shown} — {_LEVEL_WORD[lvl]}"
            self.factor_md[name].content = text
            bar = self.factor_bar[name]
            # The bar's length is the distance (full: far from it); at a singularity it keeps
            # a sliver, so that its red stays visible where the warning matters most.
            bar.value = float(min(100.0, max(MIN_BAR, 100.0 * abs(d) / (2.0 * caution))))
            bar.color = _LEVEL_BAR[lvl]

    def _overlays(self, frames: NDArray[np.float64], q: NDArray[np.float64]) -> None:
        show_locus = bool(self.locus_cb.value)
        self.locus.visible = show_locus
        self.wrist_centre.visible = show_locus
        if show_locus:
            self.wrist_centre.position = frames[5, :3, 3]
        if self.ellipsoid_cb.value:
            # Linear-velocity manipulability ellipsoid, drawn at 0.25 m per (m/s per rad/s).
            ell = velocity_ellipsoid(self.robot.params, q)
            self.ellipsoid.scale = tuple(0.25 * np.maximum(ell.semi_axes, 1e-4))
            self.ellipsoid.wxyz = quaternion_wxyz(ell.axes)
            self.ellipsoid.position = frames[6, :3, 3]
            self.ellipsoid.visible = True
        else:
            self.ellipsoid.visible = False


def _catalog() -> list[tuple[str, Any]]:
    """(label, ControllerInfo) of the thirteen controllers, grouped by family, with section."""
    try:
        from ur5core import controllers

        infos = list(controllers.catalog())
    except Exception:  # noqa: BLE001 - the scene works without the catalog
        log.warning("controller catalog not available; the Runs panel is disabled")
        return []
    order = {"regulation": 0, "tracking": 1, "cartesian": 2}
    infos.sort(key=lambda c: (order.get(str(c.family), 9), str(c.section)))
    return [(f"{str(c.family).title()} · {c.section} {c.title}", c) for c in infos]
