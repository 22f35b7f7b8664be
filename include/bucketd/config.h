/* SPDX-License-Identifier: MIT */
/*
 * config.h - the machine configuration: pins, cylinders, tracker and bus
 * settings, parsed from an INI file (see etc/reference-machine.ini and
 * bucketd.conf(5)).
 *
 * Pure: config_parse() works on a string; config_load() is the only function
 * here that touches the file system.
 */
#ifndef BUCKETD_CONFIG_H
#define BUCKETD_CONFIG_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "bucketd/dbcfile.h"
#include "bucketd/j1939.h"
#include "bucketd/strtable.h"

/* Pins of the front, in the order of docs/model.md. */
#define BKD_PIN_LIST(X) \
	X(A, "a") X(B, "b") X(C, "c") X(D, "d") X(E, "e") X(F, "f") X(G, "g") \
	X(H, "h") X(I, "i") X(J, "j") X(K, "k") X(L, "l") X(T, "t")

enum bkd_pin {
#define BKD_PIN_ENUM_(u, s) BKD_PIN_##u,
	BKD_PIN_LIST(BKD_PIN_ENUM_)
#undef BKD_PIN_ENUM_
	BKD_PIN_COUNT
};

/* [machine] front: which linkage the machine has, an index into the
 * table of fronts (front.c, whose names the key takes). */
enum bkd_front_id { BKD_FRONT_FACE_SHOVEL, BKD_FRONT_BACKHOE };

/* The three measured cylinders; the name starts their keys in [cylinders]
 * ("boom_retracted") and names them in messages. */
#define BKD_CYL_LIST(X) X(BOOM, "boom") X(STICK, "stick") X(BUCKET, "bucket")

enum bkd_cyl {
#define BKD_CYL_ENUM_(u, s) BKD_CYL_##u,
	BKD_CYL_LIST(BKD_CYL_ENUM_)
#undef BKD_CYL_ENUM_
	BKD_CYL_COUNT
};

/* What an [inputs] section can map to a signal of the integrator's DBC;
 * the name starts the input's keys ("boom", "boom_zero", ...). The three
 * cylinders come first, in the order of BKD_CYL_LIST. */
#define BKD_INPUT_LIST(X) \
	X(BOOM, "boom") X(STICK, "stick") X(BUCKET, "bucket") \
	X(SWING, "swing") X(PITCH, "pitch") X(ROLL, "roll")

enum bkd_input {
#define BKD_INPUT_ENUM_(u, s) BKD_INPUT_##u,
	BKD_INPUT_LIST(BKD_INPUT_ENUM_)
#undef BKD_INPUT_ENUM_
	BKD_INPUT_COUNT
};

/* Which tracker runs. */
enum bkd_algorithm {
	BKD_ALG_NEWTON = 1, /* Algorithm 1: one Newton step per sample */
	BKD_ALG_ROBUST = 2, /* Algorithms 2+3: singularity-robust deformation */
};

/* What the outputs report while the reference is deformed. */
enum bkd_output_mode {
	BKD_OUTPUT_DEFORMED = 0,   /* the (distorted) deformed reference, as the paper */
	BKD_OUTPUT_UNDISTORTED = 1 /* re-solved on the true geometry (default) */
};

/* The instant the cylinders' lengths of a tick describe. */
enum bkd_sample_instant {
	BKD_INSTANT_NEWEST = 0, /* each cylinder's newest sample as sampled (default) */
	BKD_INSTANT_MEDIAN = 1  /* each stroke brought to the median of the three sample times */
};

/* Name <-> value of each enum above (strtable.h): the key values of the
 * file and the command line, the pin letters ("a".."t") and the cylinder
 * names ("boom", "stick", "bucket") of every message and log line. */
BKD_DECLARE_STRING_TABLE(bkd_pin, enum bkd_pin);
BKD_DECLARE_STRING_TABLE(bkd_cyl, enum bkd_cyl);
BKD_DECLARE_STRING_TABLE(bkd_input, enum bkd_input);
BKD_DECLARE_STRING_TABLE(bkd_dbc_match, enum bkd_dbc_match);
BKD_DECLARE_STRING_TABLE(bkd_algorithm, enum bkd_algorithm);
BKD_DECLARE_STRING_TABLE(bkd_output_mode, enum bkd_output_mode);
BKD_DECLARE_STRING_TABLE(bkd_sample_instant, enum bkd_sample_instant);

#define BKD_NAME_MAX 64
#define BKD_ERR_MAX 1024

/* Limits of the key table (config.c) that other modules size things by. */
#define BKD_RATE_HZ_MAX 1000.0      /* [tracker] rate_hz and the [bus] rates */
#define BKD_RATE_HZ_MIN 0.001       /* their floor: the tick grid counts millihertz */
#define BKD_NEWTON_ITER_MAX 20      /* [tracker] newton_iterations */
/* [bus] source_address: the highest address a J1939 node may claim (0xFE
 * is the null address, 0xFF the global one); 0xB0 is the address the DBC
 * gives bucketd. */
#define BKD_SOURCE_ADDRESS_MAX J1939_ADDR_MAX
#define BKD_SOURCE_ADDRESS_DEFAULT 0xB0
/* [bus] priority: the J1939 priority of bucketd's own messages (0 is the
 * highest); 6, the DBC's, is J1939's default for proprietary messages. */
#define BKD_PRIORITY_MAX 7
#define BKD_PRIORITY_DEFAULT 6
/* [bus] address_range: the addresses a NAME that is arbitrary address
 * capable moves to when another ECU wins its address; none by default. */
struct bkd_addr_range {
	bool set;
	uint8_t lo, hi;
};
/* Software identification (PGN 65242): the program's name, then its
 * version, which the shell fills in (bkd_config.software_version). */
#define BKD_SOFTWARE_ID "bucketd"
#define BKD_VERSION_MAX 32

/* Why the outputs of a configuration without "[machine] calibrated = yes"
 * are all Valid=0; logged at start and on each reload. */
#define BKD_UNCALIBRATED_NOTE                                                   \
	"[machine] calibrated is not 'yes': this configuration is not known to " \
	"describe the machine, so every output is sent with Valid=0"

/* [inputs] */
#define BKD_PATH_MAX 256                       /* [inputs] dbc, with the NUL */
#define BKD_INPUT_REF_MAX (2 * BKD_DBC_NAME_MAX) /* "MESSAGE.SIGNAL", with the NUL */
#define BKD_INPUT_OK_MAX 8                     /* values in one *_status_ok list */

/* A comma-separated list of numbers. */
struct bkd_real_list {
	double v[BKD_INPUT_OK_MAX];
	int n;
};

/* The keys of one input whose line a later check names (config.c's rows
 * store the line they were read on). */
enum bkd_input_key {
	BKD_IKEY_SIGNAL, BKD_IKEY_STATUS, BKD_IKEY_STATUS_OK, BKD_IKEY_ZERO,
	BKD_IKEY_SCALE, BKD_IKEY_MATCH, BKD_IKEY_CANOPEN_NODE, BKD_IKEY_COUNT
};

/* One input mapped to a signal: stroke (m) or angle (rad) =
 * (physical value - zero) x scale. */
struct bkd_input_map {
	char ref[BKD_INPUT_REF_MAX];        /* "MESSAGE.SIGNAL"; "" = not mapped */
	char status_ref[BKD_INPUT_REF_MAX]; /* its health signal; "" = none */
	struct bkd_real_list status_ok;     /* its healthy values; none given: { 0 } */
	double zero;                        /* in the signal's unit, default 0 */
	double scale;                       /* m or rad per unit; 0: from the unit */
	enum bkd_dbc_match match;           /* id (default) | pgn_sa | pgn */
	int canopen_node;                   /* its CANopen node id (canopen.h); 0: not CANopen */
	int line[BKD_IKEY_COUNT];           /* where each key was set, 0: not set */

	/* Copied from the DBC by config_resolve_inputs(): */
	struct bkd_dbc_message msg;         /* the signal's message */
	struct bkd_dbc_signal sig;
	struct bkd_dbc_signal status;       /* valid when has_status */
	bool has_status;
	uint64_t status_ok_raw[BKD_INPUT_OK_MAX]; /* status_ok as the status's raw bits */
	int n_status_ok_raw;
	struct bkd_dbc_signal mux;          /* the message's multiplexor, when sig
	                                     * (or status) is multiplexed */
	double unit_scale;                  /* scale, or the unit's when 0 */
};

struct bkd_inputs {
	bool present;            /* an [inputs] section: frames as it maps them */
	bool resolved;           /* the DBC's signals are copied in */
	char dbc[BKD_PATH_MAX];  /* as written; relative to the configuration */
	int dbc_line;
	struct bkd_input_map in[BKD_INPUT_COUNT];
	double heartbeat_timeout_s; /* a CANopen node's heartbeat missing longer: a fault */
};

/* [machine] geometry_cov: the covariance of the tip's geometry in the
 * six terms it is the sum of (tipsigma.h): the three output angles'
 * offsets at given cylinder lengths (rad) and the three segments' lengths
 * (m), in that order; its upper triangle row by row. */
#define BKD_GEOM_N 6
#define BKD_GEOM_NCOV (BKD_GEOM_N * (BKD_GEOM_N + 1) / 2)
struct bkd_geom_cov {
	double v[BKD_GEOM_NCOV];
	bool set;                /* the key was given */
};

struct bkd_config {
	/* [machine] */
	char name[BKD_NAME_MAX];
	bool calibrated;                 /* describes this machine (default no) */
	enum bkd_front_id front;         /* key "front": face_shovel | backhoe */
	double boom_foot_height;         /* m, pin a above ground */
	double boom_foot_ahead_of_swing; /* m, pin a ahead of the swing axis */
	double pin_tolerance;            /* m, 1-sigma of each pin coordinate and retracted
					  * length, without geometry_cov (default 0: exact) */
	struct bkd_geom_cov geometry_cov; /* key "geometry_cov" (bucketd-calibrate) */

	/* [pins]: x, y in the machine frame at one valid pose, metres; only
	 * the front's pins (config_pin_used()), the others 0 */
	double pin[BKD_PIN_COUNT][2];

	/* [cylinders]: pin-to-pin length = retracted + stroke */
	double retracted[BKD_CYL_COUNT]; /* m */
	double stroke[BKD_CYL_COUNT];    /* m, usable stroke */

	/* [tracker] */
	double rate_hz;            /* tick rate of the tracker */
	double sigma_threshold;    /* sigma_t */
	double alpha;              /* weight on design-length perturbations */
	double beta;               /* weight on design-angle perturbations */
	int newton_iterations;     /* Newton steps per sample, >= 1 */
	enum bkd_algorithm algorithm;       /* key "algorithm": newton | robust */
	enum bkd_output_mode output;        /* key "output": deformed | undistorted */
	enum bkd_sample_instant sample_instant; /* key "sample_instant": newest | median */
	double residual_limit;     /* |C| above which tracking is lost and re-seeded, m */
	double smoothing_window;   /* s, span of the undistorted stage's smoother; 0 = none */
	double length_noise;       /* m, one sigma of a measured cylinder length */
	double motion_noise;       /* rad^2/s^3, the undistorted filter's angular acceleration; 0 = no filter */
	double tip_sigma_limit;    /* m, TipSigma above which the position frames say Distorted */

	/* [sensors] (optional section; defaults in config_defaults()) */
	double stale_after_s;      /* newest sample older than this: sensor stale */
	double invalid_after_s;    /* a sensor stale this long: outputs invalid */
	double max_speed_mps;      /* faster stroke change than this: a glitch unless
				    * the next sample confirms it (docs/bus.md) */
	double end_stop_tolerance; /* m a stroke may read past either end of its range */
	double swing_min, swing_max;   /* rad, accepted SwingAngle range */
	double swing_max_speed;    /* rad/s, the speed rule of the swing angle */

	/* [bus] (optional section) */
	uint8_t source_address;    /* J1939 source address bucketd claims first */
	uint64_t j1939_name;       /* key "name": the 64-bit J1939 NAME it claims with */
	struct bkd_addr_range address_range; /* where it may move when it loses the address */
	int priority;              /* J1939 priority of its own messages, 0..7 */
	double output_rate_hz;     /* BucketAngles, BucketRates, BucketTip (and BucketTip3D) */
	double status_rate_hz;     /* TrackerStatus */

	/* [inputs] (optional section): without it bucketd's own frames */
	struct bkd_inputs inputs;

	/* Not a key: the program's version for the software identification
	 * (options_load_config() copies bkd_options.version in). */
	char software_version[BKD_VERSION_MAX];
};

/* Fill every field with its default: the reference machine's geometry,
 * calibrated = false (the key's default). */
void config_defaults(struct bkd_config *cfg);

/*
 * Parse INI text into cfg (defaults first, then the file's keys).
 * Returns 0 on success; on failure -1 with a message in err naming the
 * line, section, key and reason, e.g.
 *   "line 12: [pins] c: expected 'x, y', got '1.5'"
 *   "[cylinders] boom_stroke: missing"
 * Required: every key of the reference file. Unknown keys are refused.
 * A parsed config is also checked with config_validate().
 */
int config_parse(const char *text, struct bkd_config *cfg, char *err, size_t errlen);

/* Read a file and config_parse() it; errors are prefixed with the path. */
int config_load(const char *path, struct bkd_config *cfg, char *err, size_t errlen);

/*
 * Set one key from its text, as a line "key = value" in [section] would:
 * the same row of the key table, the same parser, the same range check
 * and the same wording. where prefixes the message ("line 12: " for the
 * file, "--alpha: " for the command line). Returns 0, or -1 with e.g.
 *   "--alpha: [tracker] alpha: out of range: must be > 0 and <= 1e+09, got -1"
 */
int config_set(struct bkd_config *cfg, const char *section, const char *key, const char *value,
	       const char *where, char *err, size_t errlen);

/* The ranges of every key and the checks between keys (rates, stale and
 * invalid times), without the geometry: what the engine relies on. */
int config_check_keys(const struct bkd_config *cfg, char *err, size_t errlen);

/* Does the front of cfg use pin p? */
bool config_pin_used(const struct bkd_config *cfg, enum bkd_pin p);

/*
 * Copy the signals that cfg's [inputs] names out of db (the DBC file
 * named by [inputs] dbc, parsed) into cfg, and check them: each
 * MESSAGE.SIGNAL exists, a health signal is in the same message, the
 * scale is given or follows from the unit (length units for the
 * cylinders, rad or deg for the angles), pgn_sa only on 29-bit messages,
 * no signal is two inputs' nor overlaps another signal of its message,
 * and each *_status_ok value is one a raw value of the status signal
 * gives (kept as raw bits: inputs.c compares those).
 * Pure. Returns 0, or -1 with e.g.
 *   "line 40: [inputs] boom: no message MH_Bom in sensors.dbc"
 * config_load() calls it; a config parsed from text alone has
 * inputs.present && !inputs.resolved, which engine_init() refuses.
 */
int config_resolve_inputs(struct bkd_config *cfg, const struct bkd_dbc *db, char *err,
			  size_t errlen);

/* Ticks between two frames of a stream at sub Hz on a tick grid of rate
 * Hz; 0 if sub does not divide rate by a whole number. */
uint64_t config_decimation(double rate, double sub);

/*
 * Range and consistency checks on a filled config: config_check_keys()
 * and coincident pins. Whether the linkage assembles is
 * machine_validate()'s (machine.h).
 * Returns 0 or -1 with a message in err.
 */
int config_validate(const struct bkd_config *cfg, char *err, size_t errlen);

#endif
