"""Mission item kinds, one module each (model, YAML, MAVLink, flight, table row), and
their registry (``registry``); ``kind.ItemKind`` says what a kind module declares."""
