"""HTTP layer: dependencies and one router per resource (collected in app.api.router)."""
