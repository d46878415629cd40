"""The camera's gyroscope: read (its own, embedded in the file, or a separate log); synchronisation with the
footage and the correction along it build on :class:`rsfix.gyro.read.GyroLog`."""
