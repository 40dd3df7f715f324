"""The Textual ground station: the app, its screens, widgets and stylesheet."""
