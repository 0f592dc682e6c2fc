"""One AMB bench rig: plant_node, recollocation_node, controller_node (amb_bench.rig).

    ros2 launch amb_bench bench.launch.py config:=rigid_seed000 controller:=lqr \
        namespace:=/rig2 mode:=lockstep

``config``: built-in name or YAML path (the installed params files of the built-in configs
are in share/amb_bench/config); ``controller``: the controller that runs (default: the
config's ``controller.type``); ``namespace``: the rig's namespace (every topic and service
moves; /clock is remapped to NS/clock); ``mode``: lockstep or realtime.  The nodes start
with ``autostart: true``: they configure and activate themselves and close the loop.  Each
launch creates a rig key of its own (``amb_bench.rig.new_rig_key_file``: a file of mode
0600, its path the parameter ``rig_key_file``), so the nodes take each other's messages only.
"""

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

from amb_bench.rig import (
    RIG_NODES,
    clock_remapping,
    launch_parameters,
    new_rig_key_file,
    rig_namespace,
)

ARGUMENTS = (("config", "rigid_seed000", "built-in config name or YAML path"),
             ("controller", "", "controller type (empty: the config's controller.type)"),
             ("namespace", "", "namespace of the rig (empty: the root namespace)"),
             ("mode", "lockstep", "lockstep or realtime"))


def rig_nodes(context) -> list:
    """The Node actions of the rig table, with the arguments' values."""
    value = {name: LaunchConfiguration(name).perform(context) for name, _, _ in ARGUMENTS}
    parameters = launch_parameters(value["config"], value["controller"], value["mode"],
                                   str(new_rig_key_file()))
    namespace = rig_namespace(value["namespace"])
    return [Node(package=node.package, executable=node.executable, name=node.executable,
                 namespace=namespace, parameters=[parameters[node.executable]],
                 remappings=clock_remapping(namespace), output="screen")
            for node in RIG_NODES]


def generate_launch_description() -> LaunchDescription:
    return LaunchDescription([
        *(DeclareLaunchArgument(name, default_value=default, description=text)
          for name, default, text in ARGUMENTS),
        OpaqueFunction(function=rig_nodes),
    ])
