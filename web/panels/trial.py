"""The Trial tab: the trial form (object, condition, seed, speed), pause, the view, and adding an object
from a mesh file. The replay folder it holds is `workbench.web.panels.replay`'s, the live recognition folder
`workbench.web.panels.recognition`'s."""

from __future__ import annotations

import viser

from workbench.web import figures, geometry, uploads, validation
from workbench.web.panels.host import SessionHost
from workbench.web.panels.replay import NO_TRIAL
from workbench.web.trial_worker import TrialRequest
from workbench.core.errors import LimitError, WorkbenchError
from workbench.protocol.results import CONDITIONS

CAMERA_LABELS = {"pinch close-up": "pinch", "whole hand": "hand"}


class TrialPanel:
    """The Trial tab of a `workbench.web.session.Session`."""

    app: SessionHost
    client: viser.ClientHandle

    def _build_trial_tab(self, gui: viser.GuiApi) -> None:
        app = self.app
        keys = list(app.catalog.keys)
        initial = "tennis_ball" if "tennis_ball" in keys else keys[0]
        self.object_dd = gui.add_dropdown("object", keys, initial_value=initial,
                                          hint="every object of objects_ycb/catalog.json")
        with gui.add_folder("object facts", expand_by_default=True):
            self.facts_md = gui.add_markdown(figures.facts_markdown(app.catalog[initial]))
        self.condition_dd = gui.add_dropdown("condition", list(CONDITIONS), initial_value="stabilized"
                                             if app.stabilized_ready else "benchmark",
                                             hint="stabilized: the stable-grasp model sets alpha_o^r and "
                                                  "Theta_np; benchmark: the paper's baseline")
        self.seed_text = gui.add_text("seed", "0", hint="a whole number >= 0; same seed, same trial")
        self.speed_dd = gui.add_dropdown("speed", list(validation.SPEEDS), initial_value="real time (1x)",
                                         hint="playback speed of the live trial (the simulation itself runs "
                                              "faster than real time)")
        self.run_button = gui.add_button("Run trial", icon=viser.Icon.PLAYER_PLAY, color="green")
        self.pause_button = gui.add_button("Pause", icon=viser.Icon.PLAYER_PAUSE, disabled=True,
                                           hint="pause or resume the playback of your running trial")
        self.status_md = gui.add_markdown("Ready. Choose an object and press **Run trial**.")
        self.trial_limits_md = gui.add_markdown(app.config.limits.describe("trials"))
        self.phase_md = gui.add_markdown(figures.phase_markdown("open", 0.0, None))
        with gui.add_folder("live recognition (top 5)", expand_by_default=True):
            self.recognition_md = gui.add_markdown(self._recognition_text(None, -1))
        with gui.add_folder("view"):
            self.camera_group = gui.add_button_group("camera", list(CAMERA_LABELS))
            self.overlay_cb = gui.add_checkbox("object position geometry (A, B, O, C_o, α_o)", True)
            self.taxels_cb = gui.add_checkbox("fingertip taxels", True)
            self.forces_cb = gui.add_checkbox("contact points and forces", True)
        with gui.add_folder("replay a finished trial"):
            self.replay_dd = gui.add_dropdown("trial", [NO_TRIAL], initial_value=NO_TRIAL)
            self.replay_slider = gui.add_slider("time (s)", min=0.0, max=1.0, step=0.02, initial_value=0.0,
                                                disabled=True)
            self.live_button = gui.add_button("Back to live", icon=viser.Icon.BROADCAST, disabled=True)

        @self.object_dd.on_update
        def _(event: viser.GuiEvent) -> None:
            spec = app.catalog[self.object_dd.value]
            self.facts_md.content = figures.facts_markdown(spec)

        self.run_button.on_click(lambda event: self.request_trial())
        self.pause_button.on_click(lambda event: self._toggle_pause())

        @self.speed_dd.on_update
        def _(event: viser.GuiEvent) -> None:
            if event.client is None:
                return
            rec = app.stage.current
            if rec is not None and rec.request.client_id == self.id:
                app.stage.set_speed(validation.parse_speed(self.speed_dd.value), self.id)

        @self.camera_group.on_click
        def _(event: viser.GuiEvent) -> None:
            self._set_camera(CAMERA_LABELS[event.target.value])

        self.overlay_cb.on_update(lambda e: self.scene.set_overlay_visible(self.overlay_cb.value))
        self.taxels_cb.on_update(lambda e: self.scene.set_taxels_visible(self.taxels_cb.value))
        self.forces_cb.on_update(lambda e: self.scene.set_forces_visible(self.forces_cb.value))

        @self.replay_dd.on_update
        def _(event: viser.GuiEvent) -> None:
            if event.client is not None:
                self._start_replay(self.replay_dd.value)

        @self.replay_slider.on_update
        def _(event: viser.GuiEvent) -> None:
            if event.client is not None:
                self._replay_at(float(self.replay_slider.value))

        self.live_button.on_click(lambda event: self._back_to_live())
        self._build_upload_folder(gui)

    def _build_upload_folder(self, gui: viser.GuiApi) -> None:
        """The Trial tab's "add an object from a mesh file": key, mass, softness, units, then the upload."""
        from workbench.objects.catalog import SOFTNESS

        settings = self.app.config.uploads
        with gui.add_folder("add an object from a mesh file", expand_by_default=False):
            gui.add_markdown(settings.describe())
            if not settings.allowed:
                return
            self.upload_key = gui.add_text("new object key", "", hint="lower-case letters, digits, underscores")
            self.upload_mass = gui.add_text("mass (g)", "100", hint="the object's mass in grams")
            self.upload_softness = gui.add_dropdown("softness", list(SOFTNESS), initial_value="hard",
                                                    hint="contact stiffness and damping of the class")
            self.upload_units = gui.add_dropdown("mesh units", list(uploads.SCALES),
                                                 initial_value="millimetres (0.001)",
                                                 hint="the scale from the file's units to metres")
            self.upload_button = gui.add_upload_button("Upload mesh and add", icon=viser.Icon.UPLOAD,
                                                       mime_type="*/*")
            self.upload_md = gui.add_markdown("")

        @self.upload_button.on_upload
        def _(event: viser.GuiEvent) -> None:
            file = self.upload_button.value
            self.add_uploaded(file.name, file.content)

    def add_uploaded(self, filename: str, content: bytes) -> bool:
        """Add the uploaded mesh with the folder's settings; errors are shown as for any refused input."""
        self.upload_md.content = f"Building **{filename}** (convex decomposition: a few seconds)…"
        try:
            mass_kg = uploads.parse_mass_g(self.upload_mass.value)
            spec, geometry_ = self.app.add_object(filename=filename, content=content, key=self.upload_key.value,
                                                  mass_kg=mass_kg, softness=self.upload_softness.value,
                                                  scale=uploads.SCALES[self.upload_units.value])
        except WorkbenchError as exc:
            self.refuse(self.upload_md, exc)
            return False
        from workbench.objects.mesh import describe

        self.upload_md.content = "Added:\n```\n" + describe(spec, geometry_) + "\n```"
        self.object_dd.value = spec.key
        self.notify("Object added", f"{spec.key} is in the object list of every tab", color="green")
        return True

    def on_catalog_changed(self) -> None:
        """The server's catalog grew (an upload): list its objects, keeping the chosen one."""
        keys = list(self.app.catalog.keys)
        chosen = self.object_dd.value
        self.object_dd.options = keys
        if chosen in keys:
            self.object_dd.value = chosen

    def request_trial(self) -> TrialRequest | None:
        """Validate the trial form and queue the trial."""
        try:
            key = validation.parse_object(self.object_dd.value, self.app.catalog.keys)
            condition = validation.parse_condition(self.condition_dd.value)
            seed = validation.parse_seed(self.seed_text.value)
            speed = validation.parse_speed(self.speed_dd.value)
        except WorkbenchError as exc:
            self.refuse(self.status_md, exc)
            return None
        with self._lock:  # on_trial_start (stage thread) takes this lock too: no stale "waits" after "running"
            try:
                request, ahead = self.app.stage.submit(object_key=key, condition=condition, seed=seed,
                                                       client_id=self.id, speed=speed)
            except LimitError as exc:
                self.refuse(self.status_md, exc)
                return None
            if ahead and self.app.stage.position(request.request_id) is not None:
                text = (f"Your trial {request.label()} **waits**: {ahead} trial{'s' if ahead > 1 else ''} "
                        "ahead of it (one trial runs at a time, for every tab).")
                self.status_md.content = text
                self.notify("Your trial waits", text.replace("**", ""), color="yellow")
        return request

    def _toggle_pause(self) -> None:
        stage = self.app.stage
        rec = stage.current
        if rec is None or rec.request.client_id != self.id:
            self.notify("Pause", "only the tab that started the running trial can pause it", color="yellow")
            return
        if stage.paused:
            stage.resume(self.id)
            self.pause_button.label, self.pause_button.icon = "Pause", viser.Icon.PLAYER_PAUSE
        else:
            stage.pause(self.id)
            self.pause_button.label, self.pause_button.icon = "Resume", viser.Icon.PLAYER_PLAY

    def _set_camera(self, preset: str) -> None:
        pose = geometry.camera_pose(self._shown, preset)  # type: ignore[arg-type]
        camera = self.client.camera
        with self.client.atomic():
            camera.up_direction = pose.up
            camera.position = pose.position
            camera.look_at = pose.look_at

