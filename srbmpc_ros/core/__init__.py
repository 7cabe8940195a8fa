"""Pure core: numpy/scipy/osqp only. Nothing here imports rclpy, pybullet or python-can."""
