"""The REST API: ``deps`` hands routes their database and caller; one module per resource."""
