"""The FastAPI service: ``create_app(settings)`` (``api.app``), routers per resource."""
