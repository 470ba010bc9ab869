"""What the examples and the tests import at run time: the SSP format (`ssp`, `ssp_writer`), the
closed loops (`loops`), the parameter sweep (`sweep_core`), the FMI callbacks that collect an FMU's
messages (`fmi_logging`), the upright criterion (`upright`) and the reproducible zip writer
(`archive`, also the build's). scripts/setup.sh installs it editable into .venv
(`from cartpole_fmu import ssp, loops`); the build itself lives in tools/.
"""
