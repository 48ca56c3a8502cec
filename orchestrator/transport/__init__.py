"""How setpoints reach the agent FMUs and poses come back: in-process or over zenoh."""
