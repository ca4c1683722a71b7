"""Reference cloth peers for the cloth benchmark: the tube-and-legs scene and its runners."""
