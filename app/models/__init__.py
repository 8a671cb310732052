"""What the panels show, prepared from the project without Qt widgets (plus the Qt table model adapter)."""
