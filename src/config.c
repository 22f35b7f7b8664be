/* SPDX-License-Identifier: MIT */
/*
 * config.c - the machine configuration's key table: one row per key
 * (section, name, kind, field, range, unit), the range checks from the
 * same rows, and config_parse(), which reads the file's items
 * (config_ini.c) into the rows' fields (config_value.c) and checks the
 * keys together ([pins] against the front, the required keys, [inputs]
 * through config_inputs.c). Whether the pins describe a linkage that
 * assembles is machine_validate()'s (machine.h).
 *
 * Every refusal names the line (or the command-line option), the section,
 * the key and the reason. The command-line overrides of options.c go
 * through the same rows (config_set()).
 *
 * Pure: config_parse() works on a string, no globals (the tables are
 * const), no allocation. config_load() (config_load.c) reads the file.
 */
#include <math.h>
#include <stddef.h>
#include <stdio.h>
#include <string.h>

#include "bucketd/errmsg.h"
#include "bucketd/canopen.h"
#include "bucketd/config.h"
#include "bucketd/linkage.h"
#include "config_impl.h"

/* Pins further than this from pin a are a typo (mm for m), not a shovel. */
#define PIN_COORD_MAX 100.0
/* A residual_limit above this (mm typed for m) would disable the
 * lost-tracking guard. */
#define RESIDUAL_LIMIT_MAX 0.5
/* [tracker] length_noise, m (a centimetre of noise is no length sensor),
 * and motion_noise, rad^2/s^3 (well past what any cylinder drives) */
#define LENGTH_NOISE_MAX 0.01
/* [tracker] tip_sigma_limit, m: the largest TipSigma can say
 * (dbc/bucketd.dbc: 255 x 0.5 mm) */
#define TIP_SIGMA_LIMIT_MAX 0.1275
#define MOTION_NOISE_MAX 1e6
/* [machine] pin_tolerance, m: 10 cm is no drawing of a machine */
#define PIN_TOLERANCE_MAX 0.1
/* A max_speed above this (m/s of stroke) would disable the speed rule. */
#define MAX_SPEED_MAX 10.0
/* The largest end_stop_tolerance: a centimetre past an end stop is a
 * fault, not a sensor's rounding. */
#define END_STOP_TOL_MAX 0.01
/* The largest SwingAngle the signal carries (dbc/bucketd.dbc), rad. */
#define SWING_ANGLE_MAX 2147.0
/* Pin-to-pin distances below this are coincident pins. */
#define PIN_MIN_DIST 1e-3

static const char *const section_name[SEC_COUNT] = {
	"machine", "pins", "cylinders", "tracker", "sensors", "bus", "inputs",
};

#define OFF(f) offsetof(struct bkd_config, f)
#define POS { 0.0, HUGE_VAL, true }    /* > 0 */
#define ANY { -HUGE_VAL, HUGE_VAL, false }
#define COORD { -PIN_COORD_MAX, PIN_COORD_MAX, false }
#define RATE { BKD_RATE_HZ_MIN, BKD_RATE_HZ_MAX, false }
/* Weights of the deformation: above this the least-norm problem's
 * squares lose every digit (and a typo loses the robust algorithm). */
#define WEIGHT { 0.0, 1e9, true }
#define SECONDS { 0.0, 3600.0, true }
/* 0, the default: not a CANopen node */
#define CANOPEN_NODE { 0.0, CANOPEN_NODE_MAX, false }
/* A CANopen heartbeat's producer time is 16 bits of milliseconds. */
#define HEARTBEAT_TIMEOUT_MAX 65.535
#define PIN_ROW_(u, n) { SEC_PINS, n, K_PIN, OFF(pin[BKD_PIN_##u]), true, COORD, "m", NULL },
#define CYL_ROWS_(u, n)                                                                   \
	{ SEC_CYLINDERS, n "_retracted", K_REAL, OFF(retracted[BKD_CYL_##u]), true, POS, "m", NULL }, \
	{ SEC_CYLINDERS, n "_stroke", K_REAL, OFF(stroke[BKD_CYL_##u]), true, POS, "m", NULL },

#define INPUT_OFF_(u, f) OFF(inputs.in[BKD_INPUT_##u].f)
#define INPUT_ROWS_(u, n)                                                                   \
	{ SEC_INPUTS, n, K_REF, INPUT_OFF_(u, ref), false, ANY, NULL, NULL },                  \
	{ SEC_INPUTS, n "_status", K_REF, INPUT_OFF_(u, status_ref), false, ANY, NULL, NULL }, \
	{ SEC_INPUTS, n "_status_ok", K_LIST, INPUT_OFF_(u, status_ok), false, ANY, NULL, NULL }, \
	{ SEC_INPUTS, n "_zero", K_REAL, INPUT_OFF_(u, zero), false, ANY, NULL, NULL },        \
	{ SEC_INPUTS, n "_scale", K_SCALE, INPUT_OFF_(u, scale), false, ANY, NULL, NULL },     \
	{ SEC_INPUTS, n "_match", K_ENUM, INPUT_OFF_(u, match), false, ANY, NULL, bkd_dbc_match_names }, \
	{ SEC_INPUTS, n "_canopen_node", K_INT, INPUT_OFF_(u, canopen_node), false, CANOPEN_NODE, NULL, NULL },

static const struct key keys[] = {
	{ SEC_MACHINE, "name", K_NAME, OFF(name), true, ANY, NULL, NULL },
	{ SEC_MACHINE, "calibrated", K_BOOL, OFF(calibrated), false, ANY, NULL, NULL },
	{ SEC_MACHINE, "front", K_ENUM, OFF(front), false, ANY, NULL, front_names_table },
	{ SEC_MACHINE, "boom_foot_height", K_REAL, OFF(boom_foot_height), true, COORD, "m", NULL },
	{ SEC_MACHINE, "boom_foot_ahead_of_swing", K_REAL, OFF(boom_foot_ahead_of_swing), true,
	  COORD, "m", NULL },
	{ SEC_MACHINE, "pin_tolerance", K_REAL, OFF(pin_tolerance), false,
	  { 0.0, PIN_TOLERANCE_MAX, false }, "m", NULL },
	{ SEC_MACHINE, "geometry_cov", K_COV, OFF(geometry_cov), false, ANY, NULL, NULL },

	BKD_PIN_LIST(PIN_ROW_)

	BKD_CYL_LIST(CYL_ROWS_)

	{ SEC_TRACKER, "rate_hz", K_REAL, OFF(rate_hz), true, RATE, "Hz", NULL },
	{ SEC_TRACKER, "sigma_threshold", K_REAL, OFF(sigma_threshold), true, POS, NULL, NULL },
	{ SEC_TRACKER, "alpha", K_REAL, OFF(alpha), true, WEIGHT, NULL, NULL },
	{ SEC_TRACKER, "beta", K_REAL, OFF(beta), true, WEIGHT, NULL, NULL },
	{ SEC_TRACKER, "newton_iterations", K_INT, OFF(newton_iterations), true,
	  { 1.0, BKD_NEWTON_ITER_MAX, false }, NULL, NULL },
	{ SEC_TRACKER, "algorithm", K_ENUM, OFF(algorithm), false, ANY, NULL, bkd_algorithm_names },
	{ SEC_TRACKER, "output", K_ENUM, OFF(output), false, ANY, NULL, bkd_output_mode_names },
	{ SEC_TRACKER, "sample_instant", K_ENUM, OFF(sample_instant), false, ANY, NULL,
	  bkd_sample_instant_names },
	{ SEC_TRACKER, "residual_limit", K_REAL, OFF(residual_limit), false,
	  { 0.0, RESIDUAL_LIMIT_MAX, true }, "m", NULL },
	{ SEC_TRACKER, "smoothing_window", K_REAL, OFF(smoothing_window), false,
	  { 0.0, 1.0, false }, "s", NULL },
	{ SEC_TRACKER, "length_noise", K_REAL, OFF(length_noise), false,
	  { 0.0, LENGTH_NOISE_MAX, true }, "m", NULL },
	{ SEC_TRACKER, "motion_noise", K_REAL, OFF(motion_noise), false,
	  { 0.0, MOTION_NOISE_MAX, false }, "rad^2/s^3", NULL },
	{ SEC_TRACKER, "tip_sigma_limit", K_REAL, OFF(tip_sigma_limit), false,
	  { 0.0, TIP_SIGMA_LIMIT_MAX, true }, "m", NULL },

	{ SEC_SENSORS, "stale_after", K_REAL, OFF(stale_after_s), false, SECONDS, "s", NULL },
	{ SEC_SENSORS, "invalid_after", K_REAL, OFF(invalid_after_s), false, SECONDS, "s", NULL },
	{ SEC_SENSORS, "max_speed", K_REAL, OFF(max_speed_mps), false,
	  { 0.0, MAX_SPEED_MAX, true }, "m/s", NULL },
	{ SEC_SENSORS, "end_stop_tolerance", K_REAL, OFF(end_stop_tolerance), false,
	  { 0.0, END_STOP_TOL_MAX, false }, "m", NULL },
	{ SEC_SENSORS, "swing_min", K_REAL, OFF(swing_min), false,
	  { -SWING_ANGLE_MAX, SWING_ANGLE_MAX, false }, "rad", NULL },
	{ SEC_SENSORS, "swing_max", K_REAL, OFF(swing_max), false,
	  { -SWING_ANGLE_MAX, SWING_ANGLE_MAX, false }, "rad", NULL },
	{ SEC_SENSORS, "swing_max_speed", K_REAL, OFF(swing_max_speed), false,
	  { 0.0, MAX_SPEED_MAX, true }, "rad/s", NULL },

	{ SEC_BUS, "source_address", K_ADDR, OFF(source_address), false,
	  { 0.0, BKD_SOURCE_ADDRESS_MAX, false }, NULL, NULL },
	{ SEC_BUS, "name", K_NAME64, OFF(j1939_name), false, ANY, NULL, NULL },
	{ SEC_BUS, "address_range", K_ARANGE, OFF(address_range), false,
	  { 0.0, BKD_SOURCE_ADDRESS_MAX, false }, NULL, NULL },
	{ SEC_BUS, "priority", K_INT, OFF(priority), false, { 0.0, BKD_PRIORITY_MAX, false },
	  NULL, NULL },
	{ SEC_BUS, "output_rate_hz", K_REAL, OFF(output_rate_hz), false, RATE, "Hz", NULL },
	{ SEC_BUS, "status_rate_hz", K_REAL, OFF(status_rate_hz), false, RATE, "Hz", NULL },

	{ SEC_INPUTS, "dbc", K_PATH, OFF(inputs.dbc), false, ANY, NULL, NULL },
	{ SEC_INPUTS, "heartbeat_timeout", K_REAL, OFF(inputs.heartbeat_timeout_s), false,
	  { 0.0, HEARTBEAT_TIMEOUT_MAX, true }, "s", NULL },
	BKD_INPUT_LIST(INPUT_ROWS_)
};

#define NKEYS (sizeof(keys) / sizeof(keys[0]))

/* What config_parse() has seen so far: on the caller's stack, never global. */
struct parse_state {
	int line;
	int sec;                  /* current section, -1 before the first */
	bool sec_seen[SEC_COUNT];
	int key_line[NKEYS];      /* line a key was set on, 0 if not yet */
};

static const char *range_text(const struct range *r, char *buf, size_t len)
{
	if (r->hi == HUGE_VAL)
		snprintf(buf, len, "%s %g", r->lo_open ? ">" : ">=", r->lo);
	else
		snprintf(buf, len, "%s %g and <= %g", r->lo_open ? ">" : ">=", r->lo, r->hi);
	return buf;
}

static bool in_range(const struct range *r, double v)
{
	if (r->lo_open ? !(v > r->lo) : !(v >= r->lo))
		return false;
	return v <= r->hi;
}

/* The value of a numeric key as a double, for the shared range check. */
static double key_value(const struct key *k, const struct bkd_config *cfg, int coord)
{
	const char *base = (const char *)cfg + k->off;

	switch (k->kind) {
	case K_REAL:
	case K_SCALE:
		return *(const double *)(const void *)base;
	case K_PIN:
		return ((const double *)(const void *)base)[coord];
	case K_INT:
		return *(const int *)(const void *)base;
	case K_ADDR:
		return *(const uint8_t *)(const void *)base;
	default:
		return 0.0;
	}
}

static int check_name(const struct key *k, const struct bkd_config *cfg, const char *at,
		      char *err, size_t errlen)
{
	const char *name = (const char *)cfg + k->off;
	size_t n = strnlen(name, BKD_NAME_MAX);

	if (n == 0 || n >= BKD_NAME_MAX)
		return bkd_fail(err, errlen, "%s[%s] %s: must be 1 to %d characters", at,
				section_name[k->sec], k->name, BKD_NAME_MAX - 1);
	for (size_t i = 0; i < n; i++) {
		unsigned char c = (unsigned char)name[i];

		if (c < 0x20 || c == 0x7f)
			return bkd_fail(err, errlen, "%s[%s] %s: control character in the name", at,
					section_name[k->sec], k->name);
		/* the name is the location field of the J1939 ECU
		 * identification, whose fields '*' ends (docs/j1939.md) */
		if (c == '*')
			return bkd_fail(err, errlen, "%s[%s] %s: '*' in the name (it ends a field "
					"of the J1939 ECU identification)", at,
					section_name[k->sec], k->name);
	}
	return 0;
}

/* A covariance's upper triangle: finite, variances >= 0, every
 * correlation within [-1, 1] (to rounding: the file's digits). */
static int check_cov(const struct key *k, const struct bkd_geom_cov *c, const char *at,
		     char *err, size_t errlen)
{
	double d[BKD_GEOM_N];

	for (int i = 0, n = 0; i < BKD_GEOM_N; n += BKD_GEOM_N - i, i++)
		d[i] = c->v[n];
	for (int i = 0, n = 0; c->set && i < BKD_GEOM_N; i++) {
		for (int j = i; j < BKD_GEOM_N; j++, n++) {
			if (!isfinite(c->v[n]) || d[i] < 0.0 ||
			    fabs(c->v[n]) > (1.0 + 1e-4) * sqrt(d[i] * d[j]))
				return bkd_fail(err, errlen, "%s[%s] %s: not a covariance (value %d: "
						"%g)", at, section_name[k->sec], k->name, n + 1,
						c->v[n]);
		}
	}
	return 0;
}

/* Range-check key k as it is in cfg; at prefixes the message. */
static int check_key(const struct key *k, const struct bkd_config *cfg, const char *at,
		     char *err, size_t errlen)
{
	char rt[64];
	int ncoord = k->kind == K_PIN ? 2 : 1;

	if (k->kind == K_NAME)
		return check_name(k, cfg, at, err, errlen);
	if (k->kind == K_BOOL || k->kind == K_REF || k->kind == K_PATH || k->kind == K_NAME64)
		return 0;
	if (k->kind == K_ARANGE) {
		const struct bkd_addr_range *a = (const void *)((const char *)cfg + k->off);

		if (a->set && (a->lo > a->hi || !in_range(&k->r, a->hi)))
			return bkd_fail(err, errlen, "%s[%s] %s: must be LO-HI with LO <= HI <= %g, "
					"got %u-%u", at, section_name[k->sec], k->name, k->r.hi,
					a->lo, a->hi);
		return 0;
	}
	if (k->kind == K_LIST) {
		const struct bkd_real_list *l = (const void *)((const char *)cfg + k->off);

		if (l->n < 0 || l->n > BKD_INPUT_OK_MAX)
			return bkd_fail(err, errlen, "%s[%s] %s: more than %d values", at,
					section_name[k->sec], k->name, BKD_INPUT_OK_MAX);
		return 0;
	}
	if (k->kind == K_COV)
		return check_cov(k, (const void *)((const char *)cfg + k->off), at, err, errlen);
	if (k->kind == K_ENUM) {
		int v = *(const int *)(const void *)((const char *)cfg + k->off);
		size_t n;
		const char *const *names = k->names(&n);

		if (v < 0 || (size_t)v >= n || !names[v])
			return bkd_fail(err, errlen, "%s[%s] %s: invalid value %d", at,
					section_name[k->sec], k->name, v);
		return 0;
	}
	for (int c = 0; c < ncoord; c++) {
		double v = key_value(k, cfg, c);

		if (!isfinite(v))
			return bkd_fail(err, errlen, "%s[%s] %s: not finite", at,
					section_name[k->sec], k->name);
		if (!in_range(&k->r, v))
			return bkd_fail(err, errlen, "%s[%s] %s: %sout of range: must be %s%s%s, got %g",
					at, section_name[k->sec], k->name,
					k->kind == K_PIN ? (c == 0 ? "x " : "y ") : "",
					range_text(&k->r, rt, sizeof(rt)), k->unit ? " " : "",
					k->unit ? k->unit : "", v);
	}
	return 0;
}

static const struct key *find_key(int sec, const char *name, size_t *index)
{
	for (size_t i = 0; i < NKEYS; i++) {
		if ((int)keys[i].sec == sec && strcmp(keys[i].name, name) == 0) {
			*index = i;
			return &keys[i];
		}
	}
	return NULL;
}

/* A key that exists in another section: worth saying where it belongs. */
static const char *home_of(const char *name)
{
	for (size_t i = 0; i < NKEYS; i++)
		if (strcmp(keys[i].name, name) == 0)
			return section_name[keys[i].sec];
	return NULL;
}

/* Parse value into key k of cfg and range-check it; at prefixes errors. */
static int assign(const struct key *k, const char *value, struct bkd_config *cfg, const char *at,
		  char *err, size_t errlen)
{
	char buf[128];
	const char *why = config_set_value(k, value, cfg, buf, sizeof(buf));

	if (why)
		return bkd_fail(err, errlen, "%s[%s] %s: %s, got '%.64s'", at, section_name[k->sec],
				k->name, why, value);
	return check_key(k, cfg, at, err, errlen);
}

int config_set(struct bkd_config *cfg, const char *section, const char *key, const char *value,
	       const char *where, char *err, size_t errlen)
{
	const struct key *k = NULL;
	size_t ki;

	for (int i = 0; i < SEC_COUNT && !k; i++)
		if (strcmp(section, section_name[i]) == 0)
			k = find_key(i, key, &ki);
	if (!k)
		return bkd_fail(err, errlen, "%s[%s] %s: unknown key", where, section, key);
	return assign(k, value, cfg, where, err, errlen);
}

/* [inputs] keys remember their line in cfg, for the checks that come
 * after the file is read (config_resolve_inputs()). */
static void keep_line(struct bkd_config *cfg, const struct key *k, int line)
{
	static const size_t field[BKD_IKEY_COUNT] = {
		[BKD_IKEY_SIGNAL] = offsetof(struct bkd_input_map, ref),
		[BKD_IKEY_STATUS] = offsetof(struct bkd_input_map, status_ref),
		[BKD_IKEY_STATUS_OK] = offsetof(struct bkd_input_map, status_ok),
		[BKD_IKEY_ZERO] = offsetof(struct bkd_input_map, zero),
		[BKD_IKEY_SCALE] = offsetof(struct bkd_input_map, scale),
		[BKD_IKEY_MATCH] = offsetof(struct bkd_input_map, match),
		[BKD_IKEY_CANOPEN_NODE] = offsetof(struct bkd_input_map, canopen_node),
	};

	if (k->sec != SEC_INPUTS)
		return;
	if (k->off == OFF(inputs.dbc))
		cfg->inputs.dbc_line = line;
	for (int i = 0; i < BKD_INPUT_COUNT; i++)
		for (int f = 0; f < BKD_IKEY_COUNT; f++)
			if (k->off == OFF(inputs.in[0]) + (size_t)i * sizeof(struct bkd_input_map) + field[f])
				cfg->inputs.in[i].line[f] = line;
}

/* "[name]" (config_ini_next()): a section of the table, once. */
static int parse_section(struct parse_state *ps, const char *name, char *err, size_t errlen)
{
	for (int i = 0; i < SEC_COUNT; i++) {
		if (strcmp(name, section_name[i]) == 0) {
			if (ps->sec_seen[i]) {
				bkd_fail(err, errlen, "line %d: [%s]: duplicate section", ps->line, name);
				return -1;
			}
			ps->sec_seen[i] = true;
			ps->sec = i;
			return 0;
		}
	}
	bkd_fail(err, errlen, "line %d: [%.64s]: unknown section", ps->line, name);
	return -1;
}

/* "name = value" (config_ini_next()): a key of the current section, once,
 * with a value its row accepts. */
static int parse_pair(struct parse_state *ps, const char *name, const char *value,
		      struct bkd_config *cfg, char *err, size_t errlen)
{
	const struct key *k;
	const char *home;
	char at[32];
	size_t ki;

	if (ps->sec < 0) {
		bkd_fail(err, errlen, "line %d: %.64s: key before the first section", ps->line, name);
		return -1;
	}
	k = find_key(ps->sec, name, &ki);
	if (!k) {
		home = home_of(name);
		if (home)
			bkd_fail(err, errlen, "line %d: [%s] %.64s: unknown key (it belongs in [%s])",
			     ps->line, section_name[ps->sec], name, home);
		else
			bkd_fail(err, errlen, "line %d: [%s] %.64s: unknown key",
			     ps->line, section_name[ps->sec], name);
		return -1;
	}
	if (ps->key_line[ki]) {
		bkd_fail(err, errlen, "line %d: [%s] %s: duplicate key (first set on line %d)",
		     ps->line, section_name[k->sec], k->name, ps->key_line[ki]);
		return -1;
	}
	if (*value == '\0') {
		bkd_fail(err, errlen, "line %d: [%s] %s: empty value",
		     ps->line, section_name[k->sec], k->name);
		return -1;
	}
	ps->key_line[ki] = ps->line;
	snprintf(at, sizeof(at), "line %d: ", ps->line);
	keep_line(cfg, k, ps->line);
	return assign(k, value, cfg, at, err, errlen);
}

/* The pins of [pins] are those of the front: each it uses given, none
 * other (a file for one front read as another's is refused, not guessed). */
static int check_front_pins(struct bkd_config *cfg, const int key_line[NKEYS], char *err,
			    size_t errlen)
{
	const char *front = front_names_table(&(size_t){ 0 })[cfg->front];
	const struct bkd_front_desc *d = front_desc((int)cfg->front);

	for (size_t i = 0; i < NKEYS; i++) {
		bool used;

		if (keys[i].sec != SEC_PINS)
			continue;
		used = strchr(d->pins, keys[i].name[0]) != NULL;
		if (used && !key_line[i])
			return bkd_fail(err, errlen, "[pins] %s: missing (front %s uses %s)",
					keys[i].name, front, d->pins);
		if (!used && key_line[i])
			return bkd_fail(err, errlen, "line %d: [pins] %s: not a pin of front %s "
					"(its pins are %s)", key_line[i], keys[i].name, front, d->pins);
		if (!used)
			memset((char *)cfg + keys[i].off, 0, sizeof(cfg->pin[0]));
	}
	return 0;
}

int config_parse(const char *text, struct bkd_config *cfg, char *err, size_t errlen)
{
	struct parse_state ps = { .line = 0, .sec = -1 };
	struct config_ini ini;
	struct config_ini_item item;
	int rc;

	if (err && errlen)
		err[0] = '\0';
	if (!text || !cfg) {
		bkd_fail(err, errlen, "no configuration text");
		return -1;
	}
	config_defaults(cfg);

	config_ini_start(&ini, text);
	while ((rc = config_ini_next(&ini, &item, err, errlen)) > 0) {
		ps.line = ini.line;
		if (item.section ? parse_section(&ps, item.name, err, errlen)
				 : parse_pair(&ps, item.name, item.value, cfg, err, errlen))
			return -1;
	}
	if (rc < 0)
		return -1;

	if (check_front_pins(cfg, ps.key_line, err, errlen))
		return -1;
	for (size_t i = 0; i < NKEYS; i++) {
		if (keys[i].sec == SEC_PINS)
			continue; /* check_front_pins() */
		if (keys[i].required && !ps.key_line[i]) {
			bkd_fail(err, errlen, "[%s] %s: missing", section_name[keys[i].sec],
			     keys[i].name);
			return -1;
		}
	}
	cfg->inputs.present = ps.sec_seen[SEC_INPUTS];
	if (cfg->inputs.present && config_check_inputs_keys(&cfg->inputs, err, errlen))
		return -1;
	return config_validate(cfg, err, errlen);
}

/* Whole factors within this relative distance of rate / sub count as whole:
 * the quotient of two decimal rates is rarely exact in binary. */
#define DECIMATION_TOL 1e-9

uint64_t config_decimation(double rate, double sub)
{
	double q;

	if (!(sub > 0.0) || !(rate >= sub))
		return 0;
	q = rate / sub;
	if (fabs(q - nearbyint(q)) > DECIMATION_TOL * q)
		return 0;
	return (uint64_t)llround(q);
}

bool config_pin_used(const struct bkd_config *cfg, enum bkd_pin p)
{
	const struct bkd_front_desc *d = front_desc((int)cfg->front);
	const char *name = bkd_pin_to_string(p);

	return d && name && strchr(d->pins, name[0]);
}

/* Coincident pins on one body make a zero-length vector (whether the
 * linkage assembles is machine_validate()'s, machine.h). */
static int check_pins(const struct bkd_config *cfg, char *err, size_t errlen)
{
	for (int i = 0; i < BKD_PIN_COUNT; i++) {
		if (!config_pin_used(cfg, (enum bkd_pin)i))
			continue;
		for (int j = i + 1; j < BKD_PIN_COUNT; j++) {
			if (!config_pin_used(cfg, (enum bkd_pin)j))
				continue;
			double dx = cfg->pin[i][0] - cfg->pin[j][0];
			double dy = cfg->pin[i][1] - cfg->pin[j][1];

			if (hypot(dx, dy) < PIN_MIN_DIST) {
				bkd_fail(err, errlen, "[pins] %s, %s: coincident pins",
				     bkd_pin_to_string((enum bkd_pin)i), bkd_pin_to_string((enum bkd_pin)j));
				return -1;
			}
		}
	}
	return 0;
}

int config_check_keys(const struct bkd_config *cfg, char *err, size_t errlen)
{
	if (err && errlen)
		err[0] = '\0';
	for (size_t i = 0; i < NKEYS; i++)
		if (check_key(&keys[i], cfg, "", err, errlen))
			return -1;

	if (cfg->invalid_after_s < cfg->stale_after_s)
		return bkd_fail(err, errlen, "[sensors] invalid_after: must be >= stale_after (%g s), "
				"got %g", cfg->stale_after_s, cfg->invalid_after_s);
	if (!(cfg->swing_min < cfg->swing_max))
		return bkd_fail(err, errlen, "[sensors] swing_max: must be > swing_min (%g rad), "
				"got %g", cfg->swing_min, cfg->swing_max);
	/* Outputs are decimated from the tick grid by a whole factor. */
	if (!config_decimation(cfg->rate_hz, cfg->output_rate_hz))
		return bkd_fail(err, errlen, "[bus] output_rate_hz: must divide [tracker] rate_hz "
				"(%g Hz) by a whole number, got %g", cfg->rate_hz, cfg->output_rate_hz);
	if (cfg->address_range.set && !(cfg->j1939_name >> 63))
		return bkd_fail(err, errlen, "[bus] address_range: the NAME 0x%016llX is not arbitrary "
				"address capable (bit 63): give a NAME with it, or no range",
				(unsigned long long)cfg->j1939_name);
	if (!config_decimation(cfg->rate_hz, cfg->status_rate_hz))
		return bkd_fail(err, errlen, "[bus] status_rate_hz: must divide [tracker] rate_hz "
				"(%g Hz) by a whole number, got %g", cfg->rate_hz, cfg->status_rate_hz);
	return 0;
}

int config_validate(const struct bkd_config *cfg, char *err, size_t errlen)
{
	if (config_check_keys(cfg, err, errlen))
		return -1;
	return check_pins(cfg, err, errlen);
}
