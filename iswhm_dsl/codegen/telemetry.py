"""Compact health telemetry packet: Python encoder/decoder and the generated C twin (bit-exact with each other).

Packet, bit-packed least significant bit first into little-endian bytes::

    seq        8 bits    sequence number (mod 256)
    flag       1 bit     P(e) below the certified floor (iswhm_below_floor())
    fault      I bits    index k of the most likely fault slot (largest raw posterior, first on ties),
                         I = bits needed for n_faults - 1 (0 when there is one fault slot)
    q[k]       B bits    each fault slot's posterior quantised to B bits, k = 0 .. n_faults - 1
    padding    to a byte boundary (zeros)
    crc        8 bits    CRC-8 (polynomial 0x07, initial value 0, no reflection) of all bytes before it

Fault slots are the (health variable, state) pairs with state index >= 1 (state 0 is the healthy
state), in variable order. Quantisation is exact integer arithmetic on the raw posterior: for a
fixed-point posterior with P fractional bits (q15/q31: F; bfp32: 31) ``q = (raw * M + 2^(P-1)) >> P``
with ``M = 2^B - 1``, clamped to M; for float32 ``q = (uint32)(p * (float)M + 0.5f)`` in binary32.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from iswhm_dsl.errors import IswhmError

DEFAULT_BITS = 8


class TelemetryError(IswhmError):
    """A packet that does not decode (E520-E529)."""


def crc8(data: bytes) -> int:
    crc = 0
    for byte in data:
        crc ^= byte
        for _ in range(8):
            crc = ((crc << 1) ^ 0x07) & 0xFF if crc & 0x80 else (crc << 1) & 0xFF
    return crc


@dataclass(frozen=True)
class Layout:
    """The packet layout for one model and target."""

    faults: tuple[tuple[int, int], ...]      # (variable index, state index) per fault slot
    names: tuple[str, ...]                   # "Var=state" per fault slot
    bits: int = DEFAULT_BITS
    post_frac_bits: int | None = 31          # None for float32 posteriors
    prefix: str = ""                         # the build's symbol prefix (names.symbol_prefix); "" -> the model

    @property
    def index_bits(self) -> int:
        return max(len(self.faults) - 1, 0).bit_length()

    @property
    def payload_bits(self) -> int:
        return 8 + 1 + self.index_bits + self.bits * len(self.faults)

    @property
    def n_bytes(self) -> int:
        return (self.payload_bits + 7) // 8 + 1

    def to_dict(self) -> dict:
        return {"bits": self.bits, "index_bits": self.index_bits, "bytes_per_cycle": self.n_bytes,
                "fault_slots": list(self.names), "crc": "CRC-8 poly 0x07 init 0x00"}


def layout_for(tables, bits: int = DEFAULT_BITS) -> Layout:
    if not (1 <= bits <= 16):
        raise TelemetryError.at("E521", f"telemetry bits must be in 1..16, not {bits}")
    faults, names = [], []
    for v in tables.health:
        for s in range(1, tables.var_slot[v + 1] - tables.var_slot[v]):
            faults.append((v, s))
            if tables.var_names:
                names.append(f"{tables.var_names[v]}={tables.var_states[v][s]}")
            else:
                names.append(f"{v}={s}")
    t = tables.target
    frac = None if t.float_posterior else t.posterior_frac_bits
    from iswhm_dsl.codegen.names import symbol_prefix

    return Layout(tuple(faults), tuple(names), bits, frac, symbol_prefix(tables.model, tables.target.name))


def quantise(layout: Layout, raw) -> int:
    M = (1 << layout.bits) - 1
    if layout.post_frac_bits is None:
        p = np.float32(raw)
        x = np.float32(np.float32(p * np.float32(M)) + np.float32(0.5))
        q = int(x) if x < 4294967296.0 else M
    else:
        P = layout.post_frac_bits
        q = (int(raw) * M + (1 << (P - 1))) >> P
    return min(q, M)


def encode(layout: Layout, posteriors, below_floor: bool, seq: int) -> bytes:
    """The packet for one cycle; ``posteriors`` are the raw posteriors of the fault slots, in order."""
    post = list(posteriors)
    if len(post) != len(layout.faults):
        raise TelemetryError.at("E520", f"{len(post)} posteriors for {len(layout.faults)} fault slots")
    best = 0
    for k in range(1, len(post)):
        if post[k] > post[best]:
            best = k
    fields = [(seq & 0xFF, 8), (1 if below_floor else 0, 1), (best, layout.index_bits)]
    fields += [(quantise(layout, x), layout.bits) for x in post]
    acc = bitpos = 0
    for value, width in fields:
        acc |= value << bitpos
        bitpos += width
    body = acc.to_bytes((bitpos + 7) // 8, "little")
    return body + bytes([crc8(body)])


@dataclass(frozen=True)
class Packet:
    seq: int
    below_floor: bool
    fault: int
    quantised: tuple[int, ...]
    layout: Layout

    @property
    def probabilities(self) -> tuple[float, ...]:
        M = (1 << self.layout.bits) - 1
        return tuple(q / M for q in self.quantised)

    @property
    def fault_name(self) -> str:
        return self.layout.names[self.fault] if self.layout.names else str(self.fault)


def decode(layout: Layout, data: bytes) -> Packet:
    """Fields of a packet; E522 for a wrong length, E523 for a CRC mismatch, E524 for a bad fault index."""
    if len(data) != layout.n_bytes:
        raise TelemetryError.at("E522", f"packet has {len(data)} bytes, the layout {layout.n_bytes}")
    body, crc = data[:-1], data[-1]
    if crc8(body) != crc:
        raise TelemetryError.at("E523", f"CRC mismatch: packet says 0x{crc:02x}, bytes give 0x{crc8(body):02x}")
    acc = int.from_bytes(body, "little")
    pos = 0

    def take(width: int) -> int:
        nonlocal pos
        value = (acc >> pos) & ((1 << width) - 1)
        pos += width
        return value

    seq, flag, fault = take(8), take(1), take(layout.index_bits)
    q = tuple(take(layout.bits) for _ in layout.faults)
    if fault >= max(len(layout.faults), 1):
        raise TelemetryError.at("E524", f"fault index {fault} is not a fault slot (0..{len(layout.faults) - 1})")
    return Packet(seq, bool(flag), fault, q, layout)


# ---- C ---------------------------------------------------------------------------------------------
def render_c(layout: Layout, model: str, banner: str) -> dict[str, str]:
    """``iswhm_telemetry.h`` and ``iswhm_telemetry.c`` (encoder reading the evaluator; decoder)."""
    from iswhm_dsl.codegen.eval_c import short_names
    from iswhm_dsl.codegen.names import CPP_CLOSE, CPP_OPEN
    from iswhm_dsl.tables.layout import ctype_for

    n = len(layout.faults)
    if n == 0:
        raise TelemetryError.at("E525", "the model has no fault slots (health variables with more than one state)")
    M = (1 << layout.bits) - 1
    vtype = ctype_for([v for v, _ in layout.faults])
    stype = ctype_for([s for _, s in layout.faults])
    var_list = ", ".join(str(v) for v, _ in layout.faults) or "0"
    state_list = ", ".join(str(s) for _, s in layout.faults) or "0"
    if layout.post_frac_bits is None:
        quant = (f"    float x = p * {float(M)!r}f + 0.5f;\n"
                 f"    uint32_t q = x >= 4294967296.0f ? {M}u : (uint32_t)x;\n")
    else:
        P = layout.post_frac_bits
        quant = f"    uint32_t q = (uint32_t)((((uint64_t)p * {M}u) + ((uint64_t)1u << {P - 1}u)) >> {P}u);\n"
    header = f"""{banner}#ifndef ISWHM_TELEMETRY_H
#define ISWHM_TELEMETRY_H

#include <stdint.h>
#include "iswhm_eval.h"

#define ISWHM_TELEMETRY_BYTES {layout.n_bytes}u
#define ISWHM_TELEMETRY_FAULTS {n}u
#define ISWHM_TELEMETRY_BITS {layout.bits}u

typedef struct {{
    uint8_t seq;
    uint8_t below_floor;
    uint32_t fault;                         /* index of the most likely fault slot */
    uint16_t q[ISWHM_TELEMETRY_FAULTS];     /* quantised posteriors, 0 .. 2^BITS - 1 */
}} iswhm_packet_t;

extern const {vtype} iswhm_fault_var[ISWHM_TELEMETRY_FAULTS];
extern const {stype} iswhm_fault_state[ISWHM_TELEMETRY_FAULTS];

/* encode the current posteriors (after iswhm_evaluate/iswhm_differentiate) into buf */
void iswhm_telemetry_encode(uint8_t seq, uint8_t buf[ISWHM_TELEMETRY_BYTES]);
/* encode given raw posteriors of the fault slots */
void iswhm_telemetry_pack(uint8_t seq, int below_floor, const iswhm_prob_t *post, uint8_t buf[ISWHM_TELEMETRY_BYTES]);
/* 0, or -1 when the CRC or the fault index is wrong */
int iswhm_telemetry_decode(const uint8_t buf[ISWHM_TELEMETRY_BYTES], iswhm_packet_t *out);
uint8_t iswhm_crc8(const uint8_t *data, uint32_t n);

#endif /* ISWHM_TELEMETRY_H */
"""
    source = f"""{banner}#include "iswhm_telemetry.h"

const {vtype} iswhm_fault_var[ISWHM_TELEMETRY_FAULTS] = {{ {var_list} }};
const {stype} iswhm_fault_state[ISWHM_TELEMETRY_FAULTS] = {{ {state_list} }};

uint8_t iswhm_crc8(const uint8_t *data, uint32_t n)
{{
    uint32_t i, b;
    uint8_t crc = 0u;
    for (i = 0u; i < n; ++i) {{
        crc = (uint8_t)(crc ^ data[i]);
        for (b = 0u; b < 8u; ++b) {{
            crc = (uint8_t)((crc & 0x80u) ? (((uint32_t)crc << 1) ^ 0x07u) : ((uint32_t)crc << 1));
        }}
    }}
    return crc;
}}

static void put_bits(uint8_t *buf, uint32_t *pos, uint32_t value, uint32_t width)
{{
    uint32_t k;
    for (k = 0u; k < width; ++k, ++*pos) {{
        if ((value >> k) & 1u) {{
            buf[*pos >> 3] = (uint8_t)(buf[*pos >> 3] | (1u << (*pos & 7u)));
        }}
    }}
}}

static uint32_t get_bits(const uint8_t *buf, uint32_t *pos, uint32_t width)
{{
    uint32_t k, value = 0u;
    for (k = 0u; k < width; ++k, ++*pos) {{
        value |= (uint32_t)((buf[*pos >> 3] >> (*pos & 7u)) & 1u) << k;
    }}
    return value;
}}

static uint32_t quantise(iswhm_prob_t p)
{{
{quant}    return q > {M}u ? {M}u : q;
}}

void iswhm_telemetry_pack(uint8_t seq, int below_floor, const iswhm_prob_t *post, uint8_t buf[ISWHM_TELEMETRY_BYTES])
{{
    uint32_t k, pos = 0u, best = 0u;
    for (k = 0u; k < ISWHM_TELEMETRY_BYTES; ++k) {{
        buf[k] = 0u;
    }}
    for (k = 1u; k < ISWHM_TELEMETRY_FAULTS; ++k) {{
        if (post[k] > post[best]) {{
            best = k;
        }}
    }}
    put_bits(buf, &pos, seq, 8u);
    put_bits(buf, &pos, below_floor ? 1u : 0u, 1u);
    put_bits(buf, &pos, best, {layout.index_bits}u);
    for (k = 0u; k < ISWHM_TELEMETRY_FAULTS; ++k) {{
        put_bits(buf, &pos, quantise(post[k]), ISWHM_TELEMETRY_BITS);
    }}
    buf[ISWHM_TELEMETRY_BYTES - 1u] = iswhm_crc8(buf, ISWHM_TELEMETRY_BYTES - 1u);
}}

void iswhm_telemetry_encode(uint8_t seq, uint8_t buf[ISWHM_TELEMETRY_BYTES])
{{
    iswhm_prob_t post[ISWHM_TELEMETRY_FAULTS];
    uint32_t k;
    for (k = 0u; k < ISWHM_TELEMETRY_FAULTS; ++k) {{
        post[k] = iswhm_posterior(iswhm_fault_var[k], iswhm_fault_state[k]);
    }}
    iswhm_telemetry_pack(seq, iswhm_below_floor(), post, buf);
}}

int iswhm_telemetry_decode(const uint8_t buf[ISWHM_TELEMETRY_BYTES], iswhm_packet_t *out)
{{
    uint32_t k, pos = 0u;
    if (iswhm_crc8(buf, ISWHM_TELEMETRY_BYTES - 1u) != buf[ISWHM_TELEMETRY_BYTES - 1u]) {{
        return -1;
    }}
    out->seq = (uint8_t)get_bits(buf, &pos, 8u);
    out->below_floor = (uint8_t)get_bits(buf, &pos, 1u);
    out->fault = get_bits(buf, &pos, {layout.index_bits}u);
    for (k = 0u; k < ISWHM_TELEMETRY_FAULTS; ++k) {{
        out->q[k] = (uint16_t)get_bits(buf, &pos, ISWHM_TELEMETRY_BITS);
    }}
    return out->fault < ISWHM_TELEMETRY_FAULTS ? 0 : -1;
}}
"""
    P = layout.prefix or model
    PU = P.upper()
    for old, new in (("ISWHM_TELEMETRY_H", f"{PU}_TELEMETRY_H"), ("ISWHM_TELEMETRY_", f"{PU}_TELEMETRY_"),
                     ("iswhm_telemetry_", f"{P}_telemetry_"), ("iswhm_fault_", f"{P}_fault_"),
                     ("iswhm_crc8", f"{P}_crc8"), ("iswhm_packet_t", f"{P}_packet_t")):
        header, source = header.replace(old, new), source.replace(old, new)
    header = header.replace("const iswhm_prob_t *post", f"const {P}_prob_t *post")
    short = short_names(P, PU, ("telemetry_encode", "telemetry_pack", "telemetry_decode", "crc8", "fault_var",
                                "fault_state"), ("packet_t",), ("TELEMETRY_BYTES", "TELEMETRY_FAULTS", "TELEMETRY_BITS"))
    header = header.replace(f"#endif /* {PU}_TELEMETRY_H */", f"{CPP_CLOSE}\n{short}\n#endif /* {PU}_TELEMETRY_H */")
    header = header.replace('#include "iswhm_eval.h"\n', '#include "iswhm_eval.h"\n\n' + CPP_OPEN, 1)
    source = source.replace(f'#include "iswhm_telemetry.h"', '#undef ISWHM_NO_SHORT_NAMES               /* written in its build\'s short names */\n#include "iswhm_telemetry.h"', 1)
    return {"iswhm_telemetry.h": header, "iswhm_telemetry.c": source}


__all__ = ["DEFAULT_BITS", "Layout", "Packet", "TelemetryError", "crc8", "decode", "encode", "layout_for",
           "quantise", "render_c"]
