"""Drivers for the rig of Appendix A (MPU9250 over I2C, ADXL355 over SPI or I2C, 28BYJ-48 steppers over
GPIO) behind the same ports the simulator implements. Bus objects are passed in (smbus2.SMBus,
spidev.SpiDev, a gpiod line request), so the drivers run unchanged against register-level emulations."""
