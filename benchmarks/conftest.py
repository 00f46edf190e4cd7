import os

import cv2

os.environ.setdefault("PYOPENGL_PLATFORM", "egl")
cv2.setNumThreads(1)
