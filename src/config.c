/* SPDX-License-Identifier: MIT */
/*
 * config.c - the machine configuration: a small INI parser driven by one
 * table of keys and range checks from the same table. Whether the pins
 * describe a linkage that assembles is machine_validate()'s (machine.h).
 *
 * Every refusal names the line (or the command-line option), the section,
 * the key and the reason. The command-line overrides of options.c go
 * through the same rows (config_set()).
 *
 * Pure: config_parse() works on a string, no globals (the tables are
 * const), no allocation. config_load() is the only function that does I/O.
 */
#include <ctype.h>
#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "bucketd/errmsg.h"
#include "bucketd/canopen.h"
#include "bucketd/config.h"
#include "bucketd/linkage.h"
#include "config_impl.h"

/* Longest line we accept; a longer one is refused rather than split. */
#define LINE_MAX_LEN 512
/* Largest file config_load() reads: a real one is ~2 KiB. */
#define FILE_MAX_LEN (64 * 1024)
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
/* A max_speed above this (m/s of stroke) would disable the speed rule. */
#define MAX_SPEED_MAX 10.0
/* The largest end_stop_tolerance: a centimetre past an end stop is a
 * fault, not a sensor's rounding. */
#define END_STOP_TOL_MAX 0.01
/* The largest SwingAngle the signal carries (dbc/bucketd.dbc), rad. */
#define SWING_ANGLE_MAX 2147.0
/* Pin-to-pin distances below this are coincident pins. */
#define PIN_MIN_DIST 1e-3

enum section {
	SEC_MACHINE, SEC_PINS, SEC_CYLINDERS, SEC_TRACKER, SEC_SENSORS, SEC_BUS,
	SEC_INPUTS, SEC_COUNT
};

static const char *const section_name[SEC_COUNT] = {
	"machine", "pins", "cylinders", "tracker", "sensors", "bus", "inputs",
};

enum kind {
	K_NAME,   /* char name[BKD_NAME_MAX] */
	K_REAL,   /* double */
	K_PIN,    /* double[2], "x, y" */
	K_INT,    /* int */
	K_BOOL,   /* bool: yes/no, true/false, 1/0 */
	K_ENUM,   /* an enum with a string table (names) */
	K_ADDR,   /* uint8_t J1939 source address */
	K_REF,    /* char[BKD_INPUT_REF_MAX], "MESSAGE.SIGNAL"; empty: unset */
	K_PATH,   /* char[BKD_PATH_MAX]; empty: unset */
	K_LIST,   /* struct bkd_real_list, "v1, v2, ..." */
	K_SCALE,  /* double, any value but 0 */
	K_NAME64, /* uint64_t J1939 NAME, hex ("0x" optional) */
	K_ARANGE, /* struct bkd_addr_range: "LO-HI" (each as K_ADDR) or "none" */
};

/* Range of a number: lo <= v (or lo < v when lo_open), v <= hi. */
struct range {
	double lo, hi;
	bool lo_open;
};

struct key {
	enum section sec;
	const char *name;
	enum kind kind;
	size_t off;     /* offset of the field in struct bkd_config */
	bool required;
	struct range r; /* for K_REAL, K_INT, K_ADDR and both coordinates of K_PIN */
	const char *unit;
	const char *const *(*names)(size_t *n); /* K_ENUM: its string table */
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

static bool is_space(char c)
{
	return c == ' ' || c == '\t' || c == '\r' || c == '\v' || c == '\f';
}

/* Trim leading and trailing white space in place; returns the new start. */
static char *trim(char *s)
{
	char *end;

	while (is_space(*s))
		s++;
	end = s + strlen(s);
	while (end > s && is_space(end[-1]))
		*--end = '\0';
	return s;
}

/*
 * One number, the whole of s. strtod() alone would accept "1.5x" as 1.5
 * and "nan" as a number; both are refused here with their own reason.
 */
static const char *parse_real(const char *s, double *out)
{
	char *end;

	if (*s == '\0')
		return "expected a number, got nothing";
	errno = 0;
	*out = strtod(s, &end);
	if (end == s)
		return "not a number";
	while (is_space(*end))
		end++;
	if (*end != '\0')
		return "trailing garbage after the number";
	if (!isfinite(*out))
		return "not finite";
	/* ERANGE on underflow gives a usable (tiny) value; overflow is inf above. */
	return NULL;
}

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

/* "'newton' or 'robust'": the names of an enum key's table. */
static const char *names_text(const struct key *k, char *buf, size_t len)
{
	size_t n, used = 0, shown = 0, left = 0;
	const char *const *names = k->names(&n);

	buf[0] = '\0';
	for (size_t i = 0; i < n; i++)
		left += names[i] != NULL;
	for (size_t i = 0; i < n && used < len; i++) {
		if (!names[i])
			continue;
		shown++;
		used += (size_t)snprintf(buf + used, len - used, "%s'%s'",
					 shown == 1 ? "" : shown == left ? " or " : ", ", names[i]);
	}
	return buf;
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

static const char *set_pin(const char *v, double *xy)
{
	char buf[LINE_MAX_LEN];
	char *comma;
	double x, y;

	snprintf(buf, sizeof(buf), "%s", v);
	comma = strchr(buf, ',');
	if (!comma || strchr(comma + 1, ','))
		return "expected 'x, y'";
	*comma = '\0';
	if (parse_real(trim(buf), &x) || parse_real(trim(comma + 1), &y))
		return "expected 'x, y'";
	xy[0] = x;
	xy[1] = y;
	return NULL;
}

/* strtol() in base 10, or in base 16 after "0x" when hex is allowed: J1939
 * addresses read as decimal or, with 0x, as hex, as J1939 documents write
 * them; a leading 0 is never octal ("010" is 10). *end == v: no number. */
static long read_long(const char *v, bool hex, char **end)
{
	errno = 0;
	if (hex && v[0] == '0' && (v[1] == 'x' || v[1] == 'X')) {
		if (!isxdigit((unsigned char)v[2])) {
			*end = (char *)v;
			return 0;
		}
		return strtol(v + 2, end, 16);
	}
	return strtol(v, end, 10);
}

/* One address of a range, 0..255 (the exact bound is check_key()'s). */
static const char *read_address(const char *v, char **end, uint8_t *out)
{
	long n = read_long(v, true, end);

	if (*end == v)
		return "expected 'LO-HI' or 'none'";
	if (errno == ERANGE || n < 0 || n > 255)
		return "out of range";
	*out = (uint8_t)n;
	return NULL;
}

/* "128-247", "0x80 - 0xF7" or "none". */
static const char *set_range(const char *v, struct bkd_addr_range *out)
{
	struct bkd_addr_range a = { .set = true };
	const char *why;
	char *p;

	if (strcmp(v, "none") == 0) {
		*out = (struct bkd_addr_range){ .set = false };
		return NULL;
	}
	if ((why = read_address(v, &p, &a.lo)))
		return why;
	while (is_space(*p))
		p++;
	if (*p++ != '-')
		return "expected 'LO-HI' or 'none'";
	while (is_space(*p))
		p++;
	if ((why = read_address(p, &p, &a.hi)))
		return why;
	while (is_space(*p))
		p++;
	if (*p != '\0')
		return "trailing garbage after the range";
	*out = a;
	return NULL;
}

/* A 64-bit NAME: up to 16 hex digits, "0x" optional. */
static const char *set_name64(const char *v, uint64_t *out)
{
	uint64_t n = 0;
	int digits = 0;

	if (v[0] == '0' && (v[1] == 'x' || v[1] == 'X'))
		v += 2;
	for (; isxdigit((unsigned char)*v); v++, digits++) {
		int d = isdigit((unsigned char)*v) ? *v - '0' : tolower((unsigned char)*v) - 'a' + 10;

		n = n << 4 | (uint64_t)d;
	}
	if (digits == 0 || *v != '\0')
		return "expected the 64-bit NAME in hex (up to 16 digits)";
	if (digits > 16)
		return "more than 16 hex digits (64 bits)";
	*out = n;
	return NULL;
}

static const char *set_integer(const struct key *k, const char *v, void *field)
{
	char *end;
	long n;

	n = read_long(v, k->kind == K_ADDR, &end);
	if (end == v)
		return "not an integer";
	while (is_space(*end))
		end++;
	if (*end == '.' || *end == 'e' || *end == 'E')
		return "not an integer";
	if (*end != '\0')
		return "trailing garbage after the number";
	/* Gross overflow here; the exact range is check_key()'s, with its message. */
	if (errno == ERANGE || n < -1000000 || n > 1000000 ||
	    (k->kind == K_ADDR && (n < 0 || n > 255)))
		return "out of range";
	if (k->kind == K_INT)
		*(int *)field = (int)n;
	else
		*(uint8_t *)field = (uint8_t)n;
	return NULL;
}

#define STR_(x) #x
#define XSTR_(x) STR_(x)

/* "0, 3, 0x10": numbers separated by commas, at most BKD_INPUT_OK_MAX. */
static const char *set_list(const char *v, struct bkd_real_list *out)
{
	char buf[LINE_MAX_LEN];
	char *p = buf, *comma;
	struct bkd_real_list l = { .n = 0 };

	snprintf(buf, sizeof(buf), "%s", v);
	for (;;) {
		comma = strchr(p, ',');
		if (comma)
			*comma = '\0';
		if (l.n == BKD_INPUT_OK_MAX)
			return "more values than a list holds (" XSTR_(BKD_INPUT_OK_MAX) ")";
		if (parse_real(trim(p), &l.v[l.n]))
			return "expected numbers separated by commas";
		l.n++;
		if (!comma)
			break;
		p = comma + 1;
	}
	*out = l;
	return NULL;
}

static const char *set_bool(const char *v, bool *out)
{
	static const char *const yes[] = { "yes", "true", "1" };
	static const char *const no[] = { "no", "false", "0" };

	for (size_t i = 0; i < sizeof(yes) / sizeof(yes[0]); i++) {
		if (strcmp(v, yes[i]) == 0) {
			*out = true;
			return NULL;
		}
		if (strcmp(v, no[i]) == 0) {
			*out = false;
			return NULL;
		}
	}
	return "expected yes/no, true/false or 1/0";
}

/* Store the text value v of key k into cfg, or explain why not (into buf
 * when the reason is composed). */
static const char *set_key(const struct key *k, const char *v, struct bkd_config *cfg,
			   char *buf, size_t len)
{
	char *base = (char *)cfg + k->off;
	double x;
	const char *why;
	int e;

	switch (k->kind) {
	case K_NAME:
		if (strlen(v) >= BKD_NAME_MAX)
			return "too long";
		strcpy(base, v);
		return NULL;
	case K_REAL:
		if ((why = parse_real(v, &x)))
			return why;
		*(double *)(void *)base = x;
		return NULL;
	case K_SCALE:
		if ((why = parse_real(v, &x)))
			return why;
		if (x == 0.0)
			return "must not be 0 (leave the key out for the unit's scale)";
		*(double *)(void *)base = x;
		return NULL;
	case K_REF:
	case K_PATH:
		if (strlen(v) >= (k->kind == K_REF ? BKD_INPUT_REF_MAX : BKD_PATH_MAX))
			return "too long";
		strcpy(base, v);
		return NULL;
	case K_LIST:
		return set_list(v, (struct bkd_real_list *)(void *)base);
	case K_PIN:
		return set_pin(v, (double *)(void *)base);
	case K_INT:
	case K_ADDR:
		return set_integer(k, v, base);
	case K_BOOL:
		return set_bool(v, (bool *)(void *)base);
	case K_NAME64:
		return set_name64(v, (uint64_t *)(void *)base);
	case K_ARANGE:
		return set_range(v, (struct bkd_addr_range *)(void *)base);
	case K_ENUM: {
		size_t n;
		const char *const *names = k->names(&n);

		for (e = 0; (size_t)e < n; e++) {
			if (names[e] && strcmp(names[e], v) == 0) {
				*(int *)(void *)base = e;
				return NULL;
			}
		}
		snprintf(buf, len, "expected ");
		names_text(k, buf + strlen(buf), len - strlen(buf));
		return buf;
	}
	}
	return "internal: unknown kind";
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
	const char *why = set_key(k, value, cfg, buf, sizeof(buf));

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

static int parse_section(struct parse_state *ps, char *s, char *err, size_t errlen)
{
	char *close = strchr(s, ']');
	char *name;

	if (!close) {
		bkd_fail(err, errlen, "line %d: section header without ']'", ps->line);
		return -1;
	}
	if (*trim(close + 1) != '\0') {
		bkd_fail(err, errlen, "line %d: trailing garbage after the section header", ps->line);
		return -1;
	}
	*close = '\0';
	name = trim(s + 1);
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

static int parse_pair(struct parse_state *ps, char *s, struct bkd_config *cfg,
		      char *err, size_t errlen)
{
	char *eq = strchr(s, '=');
	const struct key *k;
	const char *name, *value, *home;
	char at[32];
	size_t ki;

	if (!eq) {
		bkd_fail(err, errlen, "line %d: expected 'key = value', got '%.64s'", ps->line, s);
		return -1;
	}
	*eq = '\0';
	name = trim(s);
	value = trim(eq + 1);
	if (*name == '\0') {
		bkd_fail(err, errlen, "line %d: a value without a key", ps->line);
		return -1;
	}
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
	const char *p = text;

	if (err && errlen)
		err[0] = '\0';
	if (!text || !cfg) {
		bkd_fail(err, errlen, "no configuration text");
		return -1;
	}
	config_defaults(cfg);

	while (*p) {
		const char *eol = strchr(p, '\n');
		size_t n = eol ? (size_t)(eol - p) : strlen(p);
		char line[LINE_MAX_LEN];
		char *s, *c;

		ps.line++;
		if (n >= sizeof(line)) {
			bkd_fail(err, errlen, "line %d: longer than %d characters", ps.line,
			     LINE_MAX_LEN - 1);
			return -1;
		}
		memcpy(line, p, n);
		line[n] = '\0';
		p += n + (eol ? 1 : 0);

		/* ';' and '#' start a comment anywhere: no value needs them. */
		c = strpbrk(line, ";#");
		if (c)
			*c = '\0';
		s = trim(line);
		if (*s == '\0')
			continue;
		if (*s == '[') {
			if (parse_section(&ps, s, err, errlen))
				return -1;
		} else if (parse_pair(&ps, s, cfg, err, errlen)) {
			return -1;
		}
	}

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

/* The DBC of [inputs], relative to the configuration file's directory,
 * read and resolved. The parsed database lives only while the
 * configuration loads: only the copied signals stay. */
static int load_inputs_dbc(const char *path, struct bkd_config *cfg, char *err, size_t errlen)
{
	struct bkd_dbc db = { .msg = NULL };
	int rc;
	const char *slash = strrchr(path, '/');
	char file[2 * BKD_PATH_MAX];
	char why[BKD_ERR_MAX];
	int dir = slash ? (int)(slash - path) : 0;

	if (cfg->inputs.dbc[0] == '/' || !slash)
		snprintf(file, sizeof(file), "%s", cfg->inputs.dbc);
	else if (snprintf(file, sizeof(file), "%.*s/%s", dir, path, cfg->inputs.dbc) >=
		 (int)sizeof(file))
		return bkd_fail(err, errlen, "line %d: [inputs] dbc: path too long",
				cfg->inputs.dbc_line);
	if (dbc_load(file, &db, why, sizeof(why)))
		rc = bkd_fail(err, errlen, "line %d: [inputs] dbc: %s", cfg->inputs.dbc_line, why);
	else
		rc = config_resolve_inputs(cfg, &db, err, errlen);
	dbc_free(&db);
	return rc;
}

int config_load(const char *path, struct bkd_config *cfg, char *err, size_t errlen)
{
	char buf[FILE_MAX_LEN + 1];
	char inner[BKD_ERR_MAX];
	size_t n;
	FILE *f;

	f = fopen(path, "r");
	if (!f) {
		bkd_fail(err, errlen, "%s: %s", path, strerror(errno));
		return -1;
	}
	n = fread(buf, 1, sizeof(buf), f);
	if (ferror(f)) {
		bkd_fail(err, errlen, "%s: read error", path);
		fclose(f);
		return -1;
	}
	fclose(f);
	if (n > FILE_MAX_LEN) {
		bkd_fail(err, errlen, "%s: larger than %d bytes", path, FILE_MAX_LEN);
		return -1;
	}
	buf[n] = '\0';
	if (strlen(buf) != n) {
		bkd_fail(err, errlen, "%s: contains a NUL byte", path);
		return -1;
	}
	if (config_parse(buf, cfg, inner, sizeof(inner)) ||
	    (cfg->inputs.present && load_inputs_dbc(path, cfg, inner, sizeof(inner)))) {
		bkd_fail(err, errlen, "%s: %s", path, inner);
		return -1;
	}
	return 0;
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
