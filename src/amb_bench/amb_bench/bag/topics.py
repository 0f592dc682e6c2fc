"""The bench topics a recording holds and their message types."""

TOPIC_TYPES = {
    "/amb/displacement": "amb_interfaces/msg/Displacement",
    "/amb/displacement_collocated": "amb_interfaces/msg/Displacement",
    "/amb/excitation": "amb_interfaces/msg/Displacement",
    "/amb/currents": "amb_interfaces/msg/CoilCurrents",
    "/amb/state": "amb_interfaces/msg/PlantState",
    "/amb/controller_status": "amb_interfaces/msg/ControllerStatus",
}
