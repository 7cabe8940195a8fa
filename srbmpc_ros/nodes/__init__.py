"""Thin rclpy adapters: one node per file, parameter tables, message conversions."""
