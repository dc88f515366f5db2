"""The viser 3D scene, served on its own port by the app's lifespan."""
