"""The app's shell: main window, shared context, settings, dialogs, demo opening, screenshots."""
