"""The routers: health, participant entry and session, experimenter administration."""
