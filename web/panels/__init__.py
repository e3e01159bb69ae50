"""The panels of a browser tab, one module each; `workbench.web.session.Session` puts them together."""
