"""The workflow panels (one per sidebar step) and the export wizard."""
