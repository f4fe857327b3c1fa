/* Strict, locale-independent number reading for recordings: the whole token must be a
 * decimal number, and the result is the correctly rounded double (strtod). */
#include <errno.h>
#include <limits.h>
#include <locale.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "record/recording_internal.h"

static int is_digit(char c) { return c >= '0' && c <= '9'; }

static int lower(char c) { return c >= 'A' && c <= 'Z' ? c - 'A' + 'a' : c; }

static int starts_nocase(const char *s, const char *word)
{
    for (; *word; s++, word++)
        if (lower(*s) != *word)
            return 0;
    return 1;
}

/* Length of a decimal number [+-](d+[.d*]|.d+)[(e|E)[+-]d+] spanning all of s, else 0. */
static size_t decimal_length(const char *s)
{
    const char *p = s;
    if (*p == '+' || *p == '-')
        p++;
    size_t mant = 0;
    while (is_digit(*p))
        p++, mant++;
    if (*p == '.') {
        p++;
        while (is_digit(*p))
            p++, mant++;
    }
    if (mant == 0)
        return 0;
    if (*p == 'e' || *p == 'E') {
        p++;
        if (*p == '+' || *p == '-')
            p++;
        if (!is_digit(*p))
            return 0;
        while (is_digit(*p))
            p++;
    }
    return *p ? 0 : (size_t)(p - s);
}

rec_num rec_parse_double(const char *s, double *out)
{
    if (!*s)
        return REC_NUM_EMPTY;
    const char *u = (*s == '+' || *s == '-') ? s + 1 : s;
    if (starts_nocase(u, "nan") || starts_nocase(u, "inf"))
        return REC_NUM_NONFINITE;
    size_t len = decimal_length(s);
    if (!len)
        return REC_NUM_SYNTAX;
    /* strtod reads the locale's decimal point: hand it the token with that character. */
    const char *dp = localeconv()->decimal_point;
    char small[64];
    char *copy = NULL;
    const char *text = s;
    if (dp && !(dp[0] == '.' && dp[1] == '\0')) {
        size_t dl = strlen(dp);
        size_t need = len + dl + 1;
        copy = need <= sizeof small ? small : malloc(need);
        if (!copy)
            return REC_NUM_NOMEM;
        size_t j = 0;
        for (size_t i = 0; i < len; i++) {
            if (s[i] == '.') {
                memcpy(copy + j, dp, dl);
                j += dl;
            } else {
                copy[j++] = s[i];
            }
        }
        copy[j] = '\0';
        text = copy;
    }
    char *end;
    errno = 0;
    double v = strtod(text, &end);
    int err = errno;
    int whole = *end == '\0';
    if (copy && copy != small)
        free(copy);
    if (!whole)
        return REC_NUM_SYNTAX;
    if (!isfinite(v) || (err == ERANGE && fabs(v) > 1.0))
        return REC_NUM_RANGE; /* overflow; underflow (subnormal or 0) is the rounded value */
    *out = v;
    return REC_NUM_OK;
}

rec_num rec_parse_long(const char *s, long *out)
{
    if (!*s)
        return REC_NUM_EMPTY;
    const char *p = (*s == '+' || *s == '-') ? s + 1 : s;
    if (!is_digit(*p))
        return REC_NUM_SYNTAX;
    while (is_digit(*p))
        p++;
    if (*p)
        return REC_NUM_SYNTAX;
    char *end;
    errno = 0;
    long v = strtol(s, &end, 10);
    if (errno == ERANGE)
        return REC_NUM_RANGE;
    if (*end)
        return REC_NUM_SYNTAX;
    *out = v;
    return REC_NUM_OK;
}

void rec_quote(char *buf, size_t cap, const char *s)
{
    if (!cap)
        return;
    size_t j = 0, i = 0;
    for (; s[i] && i < 40 && j + 1 < cap; i++) {
        unsigned char c = (unsigned char)s[i];
        buf[j++] = (c < 0x20 || c == 0x7f || c >= 0x80) ? '?' : (char)c;
    }
    if (s[i] && j + 4 < cap) {
        memcpy(buf + j, "...", 3);
        j += 3;
    }
    buf[j] = '\0';
}

void rec_num_describe(char *buf, size_t cap, rec_num st, const char *token)
{
    char q[48];
    rec_quote(q, sizeof q, token);
    switch (st) {
    case REC_NUM_EMPTY:
        snprintf(buf, cap, "the field is empty; expected a finite decimal number");
        break;
    case REC_NUM_NONFINITE:
        snprintf(buf, cap, "'%s' is not finite; expected a finite decimal number (NaN and "
                           "infinity are refused)", q);
        break;
    case REC_NUM_RANGE:
        snprintf(buf, cap, "'%s' is beyond the range of the number type; expected a finite "
                           "number of magnitude <= 1.7976931348623157e308 (integers: within "
                           "long)", q);
        break;
    case REC_NUM_NOMEM:
        snprintf(buf, cap, "out of memory reading '%s'", q);
        break;
    case REC_NUM_SYNTAX:
    default:
        snprintf(buf, cap, "'%s' is not a decimal number; expected digits with an optional "
                           "sign, '.' and exponent, such as -1.25e-3", q);
        break;
    }
}
