"""CAN hardware layer (python-can only, no rclpy): codecs, state machines, safety, emulators.

Modules: joint_config (YAML schema), bus_load, bus (transports), cia402 / sdo / mit_motor
(codecs), cia402_backend / mit_backend (masters), safety (supervisor), orientation (the IMU
input of the tilt limit), emulator_cia402 / emulators and motor_models (test bench),
fault_bus (fault injection), cycle (fixed-rate thread and its watchdog), settings and
interface (the backend object the node uses).
"""
