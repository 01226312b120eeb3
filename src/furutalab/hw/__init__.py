"""Running a controller on hardware: the real-time loop, the devices (simulated, serial, QUBE), the serial
protocol and its firmware emulator, the safety layer and the logs (docs/hardware.md)."""
