"""Detour's transports and process: settings, the transport-agnostic core, the error table, the HTTP
app and the ``detour`` command. Imports :mod:`schemas` and :mod:`planner`; nothing imports it."""
