"""Alembic environment and versions, shipped as package data so an installed impb can migrate."""
