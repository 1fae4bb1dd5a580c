# Sourced by the tools/ scripts that use the project's Python with the built workspace:
#   root=...; . "$root/tools/graph_env.sh"
# Sets up the venv and the build if needed (tools/fwca), then exports what a process of the
# graph (or a script importing fwca_core and fwca_sim) needs to find the code and the messages.
"$root/tools/fwca" --help >/dev/null
site=$root/ros_ws/install/lib/python3.11/site-packages
export FWCA_ROOT=$root PYTHONPATH=$root/ros_ws/build/fwca_core:$root/ros_ws/build/fwca_sim:$site
export AMENT_PREFIX_PATH=$root/ros_ws/install:$root/.venv LD_LIBRARY_PATH=$root/ros_ws/install/lib
