"""``python -m rail_dyn ...``: the ``rail-dyn`` command (``service/cli.py``)."""

from .service.cli import main

if __name__ == "__main__":
    raise SystemExit(main())
