"""MuJoCo's OpenGL backend, chosen before MuJoCo is imported.

MuJoCo decides which OpenGL context `mujoco.Renderer` creates from the environment variable
`MUJOCO_GL`, read once, when `import mujoco` first runs (glfw, which needs a display, when it is
unset). `import pinojax` therefore chooses first: a `MUJOCO_GL` the user set is kept (`egl` on
a GPU machine with NVIDIA's driver, `glfw` on a desktop, ...); otherwise EGL is used where it
can open a headless device display (Mesa's software rasterizer llvmpipe on a machine without a
GPU), else OSMesa where it is installed, and `MUJOCO_GL` is set for this process and its
children. The probe is plain ctypes (about 25 ms), so that a failed one leaves PyOpenGL free to
load another platform. Where neither works, `MUJOCO_GL` stays unset and rendering raises a
one-line `RenderError` (`pinojax.viz.render`).
"""

import ctypes
import ctypes.util
import os
import sys

HEADLESS_BACKENDS = ("egl", "osmesa")
_EGL_PLATFORM_DEVICE_EXT = 0x313F
_MAX_EGL_DEVICES = 32


def _egl_works() -> bool:
    """Whether EGL can open a headless device display, the way `mujoco.egl` does.

    Pure ctypes, so that a failed probe leaves PyOpenGL free to load another platform.
    """
    try:  # the usual name first: find_library runs ldconfig, a tenth of a second
        egl = ctypes.CDLL("libEGL.so.1")
    except OSError:
        try:
            egl = ctypes.CDLL(ctypes.util.find_library("EGL") or "libEGL.so.1")
        except OSError:
            return False
    get_proc_address = egl.eglGetProcAddress
    get_proc_address.restype = ctypes.c_void_p
    get_proc_address.argtypes = [ctypes.c_char_p]
    query_devices_address = get_proc_address(b"eglQueryDevicesEXT")
    platform_display_address = get_proc_address(b"eglGetPlatformDisplayEXT")
    if not query_devices_address or not platform_display_address:
        return False
    query_devices = ctypes.CFUNCTYPE(
        ctypes.c_uint, ctypes.c_int, ctypes.POINTER(ctypes.c_void_p), ctypes.POINTER(ctypes.c_int)
    )(query_devices_address)
    get_platform_display = ctypes.CFUNCTYPE(
        ctypes.c_void_p, ctypes.c_uint, ctypes.c_void_p, ctypes.c_void_p
    )(platform_display_address)
    initialize = egl.eglInitialize
    initialize.restype = ctypes.c_uint
    initialize.argtypes = [ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p]

    devices = (ctypes.c_void_p * _MAX_EGL_DEVICES)()
    num_devices = ctypes.c_int(0)
    if not query_devices(_MAX_EGL_DEVICES, devices, ctypes.byref(num_devices)):
        return False
    for index in range(num_devices.value):
        display = get_platform_display(_EGL_PLATFORM_DEVICE_EXT, devices[index], None)
        # Left initialized: mujoco.egl initializes the same display again, which EGL allows.
        if display and initialize(display, None, None):
            return True
    return False


def _osmesa_works() -> bool:
    """Whether libOSMesa (Mesa's off-screen software renderer) can be loaded."""
    name = ctypes.util.find_library("OSMesa")
    if name is None:
        return False
    try:
        return hasattr(ctypes.CDLL(name), "OSMesaCreateContextExt")
    except OSError:
        return False


#: Whether mujoco had been imported (and had read MUJOCO_GL) before pinojax could choose.
mujoco_imported_first = False


def choose_backend() -> str | None:
    """Set `MUJOCO_GL` to the first headless backend that works, unless it is set or mujoco
    is already imported (then its choice is made). Returns MUJOCO_GL as it now is."""
    global mujoco_imported_first
    if not os.environ.get("MUJOCO_GL") and "mujoco" in sys.modules:
        mujoco_imported_first = True
    if not os.environ.get("MUJOCO_GL") and "mujoco" not in sys.modules:
        probes = {"egl": _egl_works, "osmesa": _osmesa_works}
        backend = next((name for name in HEADLESS_BACKENDS if probes[name]()), None)
        if backend is not None:
            os.environ["MUJOCO_GL"] = backend
    return os.environ.get("MUJOCO_GL")
