"""The report printers: ``brake report NAME`` (``python -m train.reports.NAME``)."""
