"""The JSON Schemas (draft 2020-12) of the documents casws writes, shipped as package data.

A document that names its schema (``"schema": "casws.result/1"``) has it in
``<name>-<version>.json`` here: ``result-1.json``, ``sweep-1.json``,
``crosscheck-1.json``, ``designs-1.json`` and ``campaign-1.json`` (the scripts
random_designs.py and campaign.py), and ``optimize-1.json`` for ``casws.optimize/1``.
``report-1.json`` is the schema of ``report.json``, a list that names none.
"""

from __future__ import annotations

import json
from importlib import resources

__all__ = ["schema_file", "load_schema", "schema_of"]


def schema_file(schema_id: str) -> str:
    """The file name of a schema: ``"casws.result/1"`` -> ``"result-1.json"``; ``"report"`` -> ``"report-1.json"``."""
    if schema_id == "report":
        return "report-1.json"
    if not (isinstance(schema_id, str) and schema_id.startswith("casws.") and schema_id.count("/") == 1):
        raise ValueError(f"not a casws schema id: {schema_id!r}")
    name, version = schema_id[len("casws."):].split("/")
    return f"{name}-{version}.json"


def load_schema(schema_id: str) -> dict:
    """The schema (a dict) of ``schema_id`` (see :func:`schema_file`).

    Raises
    ------
    FileNotFoundError
        When casws ships no schema of that name.
    """
    path = resources.files(__name__) / schema_file(schema_id)
    if not path.is_file():
        raise FileNotFoundError(f"no schema {schema_file(schema_id)} for {schema_id} in casws/schemas")
    return json.loads(path.read_text(encoding="utf-8"))


def schema_of(doc, name: str = "") -> str | None:
    """The schema id of a document casws wrote: its ``schema`` key, or ``"report"`` for a file named
    ``report.json`` (or ``report.incomplete.json``); None for anything else."""
    if isinstance(doc, dict) and isinstance(doc.get("schema"), str) and doc["schema"].startswith("casws."):
        return doc["schema"]
    if name in ("report.json", "report.incomplete.json"):
        return "report"
    return None
