"""PPLC: offline learning of a swing-speed controller for cutter suction dredgers.

The method follows Wei et al., "PPLC: Data-driven offline learning approach
for excavating control of cutter suction dredgers". One module per concept;
see docs/architecture.md (stages, contracts, layout) and the README.
"""

__version__ = "0.1.0"
