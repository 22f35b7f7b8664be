/* SPDX-License-Identifier: MIT */
/*
 * frames.h - bucketd's CAN messages in physical units, on top of the codec
 * that cantools generates from dbc/bucketd.dbc (src/bucketd_dbc.[ch]).
 *
 * Pure: no I/O, no allocation, no globals. The generated code only packs
 * and unpacks raw integers; this layer adds what it lacks: identifiers with
 * the configured source address, clamping of values that do not fit their
 * signal (never a NaN or a wrapped integer on the bus), and a readable
 * rendering of a frame for inspection.
 *
 * Identifiers are SAE J1939 proprietary-B, priority 6: 0x18FF<PS><SA>.
 * Inputs are matched exactly (each sensor has its own source address);
 * outputs carry bucketd's configured source address in the low byte.
 */
#ifndef BUCKETD_FRAMES_H
#define BUCKETD_FRAMES_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "bucketd/can_frame.h"
#include "bucketd/config.h"

enum bkd_msg {
	BKD_MSG_NONE = -1,
	/* inputs */
	BKD_MSG_BOOM_CYLINDER,
	BKD_MSG_STICK_CYLINDER,
	BKD_MSG_BUCKET_CYLINDER,
	BKD_MSG_SWING,
	/* outputs */
	BKD_MSG_BUCKET_ANGLES,
	BKD_MSG_BUCKET_TIP,
	BKD_MSG_TRACKER_STATUS,
	BKD_MSG_BUCKET_TIP_3D,
	BKD_MSG_TRACKER_COUNTERS,
	BKD_MSG_BUCKET_RATES,
	BKD_MSG_BUS_HEALTH,
	BKD_MSG_COUNT
};

#define BKD_FRAME_DLC 8          /* every bucketd message is 8 bytes */
#define BKD_DEFAULT_SA BKD_SOURCE_ADDRESS_DEFAULT /* outputs' source address in the DBC */
#define BKD_COUNTER_MASK 0x0Fu   /* rolling counters are 4 bits */
#define BKD_CAN_FD_COUNT_MASK 0x07u /* TrackerCounters.CanFd is 3 bits */

/* StaleSensors bits, in TrackerStatus (boom=1 stick=2 bucket=4). */
#define BKD_STALE_BIT(cyl) (1u << (cyl))

/* The message's DBC name, e.g. "BucketAngles"; "?" for an invalid m. */
const char *frames_name(enum bkd_msg m);

/* 29-bit identifier of m. For outputs, sa replaces the DBC's source
 * address; inputs ignore sa. 0 for an invalid m. */
uint32_t frames_id(enum bkd_msg m, uint8_t sa);

/* Which message a frame identifier is: inputs by their exact identifier,
 * outputs by PGN with any source address (so the inspection tool decodes
 * any bucketd on the bus). BKD_MSG_NONE for standard ids and strangers. */
enum bkd_msg frames_lookup(uint32_t id, bool extended);

bool frames_is_output(enum bkd_msg m);

/* The input message of cylinder c (BKD_CYL_BOOM -> BKD_MSG_BOOM_CYLINDER). */
enum bkd_msg frames_cylinder_msg(enum bkd_cyl c);

/* ------------------------------------------------------------ values */

/* BoomCylinder, StickCylinder, BucketCylinder. */
struct bkd_cylinder_msg {
	double stroke;     /* m from fully retracted */
	uint8_t status;    /* SensorStatus, 0 = healthy */
};

struct bkd_swing_msg {
	double angle;      /* SwingAngle, rad */
	uint8_t status;    /* SensorStatus, 0 = healthy */
};

/* Bits every position output carries, so one message stands alone. */
struct bkd_out_bits {
	bool valid;        /* usable; 0 means the values are zero, not a guess */
	bool distorted;    /* from a deformed reference near a singularity */
	bool saturated;    /* a value was clamped to its signal's range */
	bool stale;        /* a cylinder is stale; computed from a held sample */
	uint8_t counter;   /* rolling counter, tick index mod 16 */
};

struct bkd_angles_msg {
	double boom, stick, bucket; /* rad, machine frame */
	struct bkd_out_bits bits;
};

/* BucketRates: the time derivatives of BucketAngles' angles. */
struct bkd_rates_msg {
	double boom, stick, bucket; /* rad/s */
	struct bkd_out_bits bits;
	double sample_age;  /* s: age of the instant the rates belong to;
			     * saturates at BKD_RATES_AGE_MAX_MS on the bus
			     * without clamping Valid (it is a figure, not a
			     * rate) */
};

#define BKD_RATES_AGE_MAX_MS 255 /* BucketRates.SampleAge is 8 bits of 1 ms */

struct bkd_tip_msg {
	double x, y;       /* m, machine frame, origin at pin a */
	struct bkd_out_bits bits;
};

struct bkd_tip3d_msg {
	double x, y, z;    /* m, origin on the swing axis at ground level */
	struct bkd_out_bits bits;
	bool tilt_applied; /* levelled by the chassis pitch and roll */
};

struct bkd_status_msg {
	double sigma;       /* saturates at 6.5535; NaN encodes as 0 */
	double residual;    /* m; saturates at 65.535 mm; NaN encodes as the max */
	double deformation; /* saturates at 4.095; NaN encodes as the max */
	bool valid, singular, distorted, unresolved, reseeded;
	uint8_t stale_sensors; /* BKD_STALE_BIT() mask, 3 bits */
	uint8_t rejected;      /* rejected input frames mod 256 */
	uint8_t counter;
};

/*
 * Why an input frame of ours was refused: one class per TrackerCounters
 * signal; TrackerStatus.Rejected is their sum. X(ENUM, name, DBC signal).
 * Frames that are not ours (UnknownId) and error frames are counted but
 * are not rejections.
 */
#define BKD_REJECT_LIST(X)                          \
	X(BAD_DLC, "bad_dlc", "BadDlc")             \
	X(OUT_OF_RANGE, "out_of_range", "OutOfRange") \
	X(TOO_FAST, "too_fast", "TooFast")          \
	X(SENSOR_FAULT, "sensor_fault", "SensorFault") \
	X(CAN_FD, "can_fd", "CanFd")

enum bkd_reject {
#define BKD_REJECT_ENUM_(u, n, s) BKD_REJECT_##u,
	BKD_REJECT_LIST(BKD_REJECT_ENUM_)
#undef BKD_REJECT_ENUM_
	BKD_REJECT_COUNT
};

/* "bad_dlc", ... (logs, --stats) and "BadDlc", ... (the DBC's signals). */
BKD_DECLARE_STRING_TABLE(bkd_reject, enum bkd_reject);
BKD_DECLARE_STRING_TABLE(bkd_reject_signal, enum bkd_reject);

/* Per-class counters, each mod 256 on the bus (CanFd: mod 8). */
struct bkd_counters_msg {
	uint8_t rejected[BKD_REJECT_COUNT];
	uint8_t unknown_id, error_frames, reseeds;
	bool uncalibrated;  /* the configuration is not [machine] calibrated */
	uint8_t counter;
};

/* BusHealth: the shell's counts of the bus's trouble, each mod 65536 on
 * the bus (clock_steps mod 256), and whether any grew since the last;
 * the J1939 requests never answered (mod 8). */
struct bkd_bus_health_msg {
	uint16_t tx_dropped, late_unsent, rx_dropped;
	bool trouble;
	uint8_t clock_steps;
	uint8_t counter;
	uint8_t requests_dropped;
};

/* A decoded frame: msg says which member of u holds the values. */
struct bkd_decoded {
	enum bkd_msg msg;
	union {
		struct bkd_cylinder_msg cylinder;
		struct bkd_swing_msg swing;
		struct bkd_angles_msg angles;
		struct bkd_rates_msg rates;
		struct bkd_tip_msg tip;
		struct bkd_tip3d_msg tip3d;
		struct bkd_status_msg status;
		struct bkd_counters_msg counters;
		struct bkd_bus_health_msg bus;
	} u;
};

/* ------------------------------------------------------------ encode */

/*
 * Encoders fill f (extended id, len 8, data) and return 0 when every value
 * fitted, 1 when one was clamped to its signal's range or was not finite
 * (NaN and infinities encode as 0). In the position outputs a clamped
 * value also sets Saturated and clears Valid: a clamped position is not
 * the position. Counters are taken mod 16.
 */
int frames_encode_cylinder(enum bkd_msg m, const struct bkd_cylinder_msg *v, struct bkd_frame *f);
int frames_encode_swing(const struct bkd_swing_msg *v, struct bkd_frame *f);
int frames_encode_angles(const struct bkd_angles_msg *v, uint8_t sa, struct bkd_frame *f);
int frames_encode_rates(const struct bkd_rates_msg *v, uint8_t sa, struct bkd_frame *f);
int frames_encode_tip(const struct bkd_tip_msg *v, uint8_t sa, struct bkd_frame *f);
int frames_encode_tip3d(const struct bkd_tip3d_msg *v, uint8_t sa, struct bkd_frame *f);
int frames_encode_status(const struct bkd_status_msg *v, uint8_t sa, struct bkd_frame *f);
int frames_encode_counters(const struct bkd_counters_msg *v, uint8_t sa, struct bkd_frame *f);
int frames_encode_bus_health(const struct bkd_bus_health_msg *v, uint8_t sa, struct bkd_frame *f);

/* ------------------------------------------------------------ decode */

/*
 * Decode any bucketd frame into physical values. Returns 0, or -1 with a
 * reason in err: "not a bucketd frame", "remote request", "error frame",
 * "BucketTip: DLC 3, expected 8".
 */
int frames_decode(const struct bkd_frame *f, struct bkd_decoded *out, char *err, size_t errlen);

/*
 * Render a frame as one readable line with message name, signal names,
 * values and units, in the style of `cantools decode --single-line`:
 *   BoomCylinder(Stroke: 1.25000 m, SensorStatus: 0)
 *   BucketAngles(BoomAngle: 0.5236 rad, StickAngle: -1.2000 rad, ...,
 *                Valid: 1, Distorted: 0, Saturated: 0, Stale: 0, Counter: 7)
 * Each value is printed with as many decimals as its resolution needs.
 * Returns the length of the line (truncated to fit buf, like snprintf),
 * or -1 with the reason of frames_decode() in buf when the frame is not
 * a well-formed bucketd frame.
 */
int frames_describe(const struct bkd_frame *f, char *buf, size_t len);

#endif
