"""The UDP ports IMC nodes announce themselves on (DUNE's discovery ports): a constant the CLI needs
without loading imcpy."""

DISCOVERY_PORTS: tuple[int, ...] = (30100, 30101, 30102, 30103, 30104)
