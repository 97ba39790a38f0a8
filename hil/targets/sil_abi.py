"""The C SIL ABI (``board/sil/lf_sil.h``, docs/sil.md) through cffi, in ABI mode: a user's
library loads without a compiler at run time, and the declarations are the header's own text.

cffi rather than ctypes: the ABI is declared once, as C (``CDEF`` is the header's cdef block,
verbatim — ``tests/test_sil_target.py`` checks that), instead of a hand-kept mirror of every
struct that can drift; and a cffi call costs less than a ctypes one in the per-step path.
"""

from __future__ import annotations

import hashlib
from pathlib import Path

from hil.errors import HilError

ABI_VERSION = 1
SYMBOLS = ("lf_sil_abi_version", "lf_sil_create", "lf_sil_destroy", "lf_sil_config", "lf_sil_apply",
           "lf_sil_set_mode", "lf_sil_step", "lf_sil_read_telemetry", "lf_sil_read_map_info",
           "lf_sil_read_map_column", "lf_sil_identify")

CDEF = """\
#define LF_SIL_ABI_VERSION 1
#define LF_SIL_MAX_SENSORS 16
#define LF_SIL_TEL_COUNT 18      /* TELEMETRY fields, bit = index (below) */
#define LF_SIL_MAP_COLUMNS 14    /* MAP_DATA columns: 0..10 have `rows` values, 11..13 `profile_rows` */

/* modes (the order of firmware_ref.interface.MODES) */
enum { LF_SIL_MODE_IDLE = 0, LF_SIL_MODE_CALIBRATE = 1, LF_SIL_MODE_MAPPING = 2, LF_SIL_MODE_FAST = 3 };
/* capabilities, as the protocol's HELLO: telemetry, map (map_info/map_column), fast lap */
enum { LF_SIL_CAP_TELEMETRY = 1, LF_SIL_CAP_MAP = 2, LF_SIL_CAP_FAST_LAP = 4 };

/* telemetry field indices (docs/protocol.md, TELEMETRY): booleans 0/1; stop_reason 0 "",
 * 1 line_lost, 2 map_end, 3 no_map */
enum {
    LF_SIL_TEL_T_S, LF_SIL_TEL_H_M, LF_SIL_TEL_LINE_FOUND, LF_SIL_TEL_CROSSING, LF_SIL_TEL_X_M, LF_SIL_TEL_Y_M,
    LF_SIL_TEL_THETA_RAD, LF_SIL_TEL_S_M, LF_SIL_TEL_LINE_X_M, LF_SIL_TEL_LINE_Y_M, LF_SIL_TEL_V_BASE_MPS,
    LF_SIL_TEL_U_LINE_MPS, LF_SIL_TEL_V_TARGET_LEFT_MPS, LF_SIL_TEL_V_TARGET_RIGHT_MPS,
    LF_SIL_TEL_V_EST_LEFT_MPS, LF_SIL_TEL_V_EST_RIGHT_MPS, LF_SIL_TEL_VBAT_V, LF_SIL_TEL_STOP_REASON
};

/* map columns (docs/protocol.md, map dump) */
enum {
    LF_SIL_MAP_T_S, LF_SIL_MAP_LINE_X, LF_SIL_MAP_LINE_Y, LF_SIL_MAP_LINE_S, LF_SIL_MAP_LINE_K,
    LF_SIL_MAP_LINE_FOUND, LF_SIL_MAP_ROBOT_X, LF_SIL_MAP_ROBOT_Y, LF_SIL_MAP_ROBOT_THETA, LF_SIL_MAP_ROBOT_S,
    LF_SIL_MAP_ROBOT_K, LF_SIL_MAP_PROFILE_S, LF_SIL_MAP_PROFILE_K, LF_SIL_MAP_PROFILE_V
};

/* SensorFrame (docs/frames.md): the first sensor_count values of adc are valid; adc[0] is the
 * rightmost sensor; counters wrap mod 2^16. */
typedef struct {
    uint32_t t_us;
    uint16_t adc[16];
    uint16_t enc_left, enc_right;
    int16_t gyro[3], accel[3], mag[3];
    uint16_t vbat_adc;
} lf_sil_sensor_frame;

/* ActuatorFrame: duty in 0.01 % of PWM (-10000..10000, + forward); brake only at duty 0 */
typedef struct {
    int16_t duty_left, duty_right;
    uint8_t brake;
} lf_sil_actuator_frame;

/* the fields of the last step: bit i of mask set = value[i] holds field i (LF_SIL_TEL_*) */
typedef struct {
    uint32_t mask;
    float value[18];
} lf_sil_telemetry;

typedef struct {
    uint32_t rows, profile_rows;  /* samples of the last mapping lap; of the planned profile (0: none) */
    uint8_t truncated;            /* the memory budget ran out */
    double v_corner_mps;          /* eq. 4.1 (NaN: no profile) */
    double offset_m;              /* the bar offset the map was made with */
} lf_sil_map_info;

/* strings stay valid until the next lf_sil_apply or lf_sil_destroy of the instance */
typedef struct {
    const char *name, *version, *build_id;
    uint32_t capabilities;        /* LF_SIL_CAP_* */
} lf_sil_identity;

typedef struct lf_sil lf_sil;    /* one firmware instance, opaque to the rig */

/* LF_SIL_ABI_VERSION of the header the library was built with */
uint32_t lf_sil_abi_version(void);
/* a new instance with the firmware's defaults, mode idle; NULL if out of memory */
lf_sil *lf_sil_create(void);
void lf_sil_destroy(lf_sil *s);
/* one CONFIG entry (docs/protocol.md: FirmwareConfig's field names, enumerations as indices).
 * 0: taken (or a key the firmware does not know: ignored); non-zero: refused, and a one-line
 * reason that names the key is written to error (error_size bytes, NUL included). */
int lf_sil_config(lf_sil *s, const char *key, double value, char *error, uint32_t error_size);
/* the entries given since the last apply take effect: start over (mode idle, no map,
 * uncalibrated); non-zero: refused, with the reason in error */
int lf_sil_apply(lf_sil *s, char *error, uint32_t error_size);
/* LF_SIL_MODE_*; non-zero: refused */
int lf_sil_set_mode(lf_sil *s, uint8_t mode);
/* one control tick; non-zero: the firmware failed (the run fails with this code) */
int lf_sil_step(lf_sil *s, const lf_sil_sensor_frame *in, lf_sil_actuator_frame *out);
/* the telemetry of the last step; 0: none */
int lf_sil_read_telemetry(const lf_sil *s, lf_sil_telemetry *out);
/* the map of the last mapping lap; non-zero: no map */
int lf_sil_read_map_info(const lf_sil *s, lf_sil_map_info *out);
/* up to max values of column from row first on; returns how many it wrote */
uint32_t lf_sil_read_map_column(const lf_sil *s, uint8_t column, uint32_t first, float *values, uint32_t max);
void lf_sil_identify(const lf_sil *s, lf_sil_identity *out);
"""


def _ffi():
    from hil.extras import require

    cffi = require("cffi", "sil", "--target sil")
    ffi = cffi.FFI()
    ffi.cdef(CDEF)
    return ffi


def file_digest(path: Path) -> str:
    """12 hex digits of the file's SHA-256: the library's part of the run's build id."""
    with open(path, "rb") as fh:
        return hashlib.file_digest(fh, "sha256").hexdigest()[:12]


class SilLibrary:
    """One shared library of the SIL ABI, loaded and checked: every symbol there, the ABI version equal."""

    def __init__(self, path: Path, spec: str) -> None:
        self.path, self.spec = path, spec
        if not path.is_file():
            raise HilError(f"--target {spec}: no such library '{path}'")
        self.ffi = _ffi()
        try:
            self.lib = self.ffi.dlopen(str(path.resolve()))
        except OSError as err:
            reason = str(err).strip().splitlines()[0] if str(err).strip() else type(err).__name__
            raise HilError(f"--target {spec}: cannot load '{path}': {reason}") from None
        missing = [name for name in SYMBOLS if not self._has(name)]
        if missing:
            raise HilError(f"--target {spec}: '{path}' is not a SIL library: no symbol {missing[0]} "
                           f"({len(missing)} of {len(SYMBOLS)} missing; board/sil/lf_sil.h)")
        version = self.lib.lf_sil_abi_version()
        if version != ABI_VERSION:
            raise HilError(f"--target {spec}: '{path}' has SIL ABI version {version}, the rig {ABI_VERSION} "
                           f"(rebuild it against board/sil/lf_sil.h)")
        self.digest = file_digest(path)

    def _has(self, name: str) -> bool:
        try:
            getattr(self.lib, name)
        except AttributeError:
            return False
        return True

    def text(self, pointer, what: str) -> str:
        """A C string of the library (NULL: an error naming ``what``)."""
        if pointer == self.ffi.NULL:
            raise HilError(f"--target {self.spec}: lf_sil_identify gave no {what}")
        return self.ffi.string(pointer).decode("utf-8", errors="replace")
