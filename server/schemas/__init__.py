"""The API's pydantic schemas: Create (input) and Public (output) shapes, never ORM rows."""
