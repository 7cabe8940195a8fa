"""Test-run environment: settings every rclpy process on these machines needs."""
import os
import random
import tempfile
from pathlib import Path

os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
os.environ.setdefault('ROS_DOMAIN_ID', str(random.SystemRandom().randint(1, 100)))
os.environ.setdefault('ROS_LOG_DIR', tempfile.mkdtemp(prefix='srbmpc_roslog_'))
os.environ.setdefault('OPENBLAS_NUM_THREADS', '1')
os.environ.setdefault('MPLBACKEND', 'Agg')
_profile = Path(__file__).resolve().parents[1] / 'config' / 'ros' / 'fastdds_fast_discovery.xml'
if _profile.exists():
    os.environ.setdefault('FASTRTPS_DEFAULT_PROFILES_FILE', str(_profile))
