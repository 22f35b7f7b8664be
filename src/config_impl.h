/* SPDX-License-Identifier: MIT */
/*
 * config_impl.h - what the configuration's modules share, private to
 * them: the row type of the key table and the text helpers. config.c
 * (the key table, its checks and config_parse()) calls config_ini.c (the
 * INI syntax, item by item), config_value.c (a key's text into its field,
 * by the row's kind) and config_inputs.c (the [inputs] keys together, and
 * their signals resolved against the DBC); none of them calls config.c.
 * config_load.c (the file, then the DBC) is above them all.
 */
#ifndef BUCKETD_CONFIG_IMPL_H
#define BUCKETD_CONFIG_IMPL_H

#include <stdbool.h>
#include <stddef.h>
#include <string.h>

#include "bucketd/config.h"

/* Longest line we accept; a longer one is refused rather than split. */
#define LINE_MAX_LEN 512

enum section {
	SEC_MACHINE, SEC_PINS, SEC_CYLINDERS, SEC_TRACKER, SEC_SENSORS, SEC_BUS,
	SEC_INPUTS, SEC_COUNT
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
	K_COV,    /* struct bkd_geom_cov: BKD_GEOM_NCOV numbers, a covariance's upper triangle */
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

static inline bool is_space(char c)
{
	return c == ' ' || c == '\t' || c == '\r' || c == '\v' || c == '\f';
}

/* Trim leading and trailing white space in place; returns the new start. */
static inline char *trim(char *s)
{
	char *end;

	while (is_space(*s))
		s++;
	end = s + strlen(s);
	while (end > s && is_space(end[-1]))
		*--end = '\0';
	return s;
}

/* The INI reader (config_ini.c): config_ini_start() on the text, then
 * config_ini_next() until it returns 0 (the end) or -1 (a line the
 * syntax refuses: the message in err names the line). Each 1 is an item:
 * a section header, its name; or a pair, key and value, both trimmed
 * (the key not empty, the value maybe), valid until the next call. */
struct config_ini {
	const char *p;          /* the text not yet read */
	int line;               /* number of the line last read */
	char buf[LINE_MAX_LEN]; /* that line, cut into the item's strings */
};

struct config_ini_item {
	bool section;      /* "[name]", else "name = value" */
	const char *name;
	const char *value; /* a pair's */
};

void config_ini_start(struct config_ini *r, const char *text);
int config_ini_next(struct config_ini *r, struct config_ini_item *it, char *err, size_t errlen);

/* Store the text value v of key k into cfg, or explain why not (into buf
 * when the reason is composed): config_value.c. The range check is
 * config.c's (check_key()). */
const char *config_set_value(const struct key *k, const char *v, struct bkd_config *cfg,
			     char *buf, size_t len);

/* The keys of [inputs] together: the cylinders and the file are needed,
 * an input's other keys need the input, a status list its status signal,
 * and the tilt needs pitch, roll and the swing of the 3-D tip
 * (config_inputs.c). */
int config_check_inputs_keys(const struct bkd_inputs *in, char *err, size_t errlen);

#endif
