"""The virtual Due: the PERSEUS Due image executed in an emulated SAM3X8E (docs/virtual-due.md)."""
