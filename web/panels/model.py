"""The Stable grasp tab: the Gaussian-mixture stable-grasp model's figure."""

from __future__ import annotations

import numpy as np
import viser

from workbench.web.panels.host import SessionHost


class ModelPanel:
    """The Stable grasp tab of a `workbench.web.session.Session`."""

    app: SessionHost

    def _build_model_tab(self, gui: viser.GuiApi) -> None:
        gui.add_markdown("The stable-grasp model (Gaussian mixture regression): for a contact distance d it "
                         "gives the target object position α_o^r and the non-proximal joints Θ_np.")
        self.model_md = gui.add_markdown("")
        self.model_image = gui.add_image(np.full((8, 8, 3), 255, np.uint8), format="png", visible=False)
        reload_button = gui.add_button("Reload the model", icon=viser.Icon.REFRESH)
        reload_button.on_click(lambda event: self.show_model(refresh=True))
        self.show_model()

    def show_model(self, *, refresh: bool = False) -> None:
        image, message = self.app.model_figure(refresh=refresh)
        self.model_md.content = message if image is not None else f"⚠ {message}"
        if image is not None:
            self.model_image.image = image
        self.model_image.visible = image is not None
