"""OpenEXR's PIZ decompression in Python and numpy: a range-compression bitmap, a Huffman code of 16-bit
words, then an inverse 2-D Haar wavelet per channel (OpenEXR's ImfPizCompressor.cpp, ImfHuf.cpp and
ImfWav.cpp, followed step by step so that every value decodes bit for bit as OpenEXR decodes it).

The Huffman decoder is a Python loop (about a microsecond per 16-bit word): PIZ files read, but more
slowly than the other compressions; the wavelet is vectorised with numpy, one level at a time.
"""

import struct

import numpy


class PizError(ValueError):
    """Corrupt PIZ data; exr.py adds the file name."""


_USHORT_RANGE = 1 << 16
_BITMAP_SIZE = _USHORT_RANGE >> 3
# ImfHuf.cpp
_ENCODING_SIZE = (1 << 16) + 1
_DECODING_BITS = 14
_DECODING_MASK = (1 << _DECODING_BITS) - 1
_SHORT_ZEROCODE_RUN, _LONG_ZEROCODE_RUN = 59, 63
_SHORTEST_LONG_RUN = 2 + _LONG_ZEROCODE_RUN - _SHORT_ZEROCODE_RUN


# ---- Huffman ----

def _code_lengths(data, at, first, last):
    """hufUnpackEncTable: the code length of every symbol first..last (6 bits each, runs of zero lengths
    coded as 59..62 or 63 + 8 bits). Returns (lengths, the byte offset after the table)."""
    lengths = numpy.zeros(_ENCODING_SIZE, dtype=numpy.int64)
    bits, count, symbol = 0, 0, first
    end = len(data)

    def take(n):
        nonlocal bits, count, at
        while count < n:
            if at >= end:
                raise PizError("the Huffman code table is cut short")
            bits = ((bits << 8) | data[at]) & 0xFFFFFFFFFFFF
            at += 1
            count += 8
        count -= n
        return (bits >> count) & ((1 << n) - 1)

    while symbol <= last:
        length = take(6)
        if length == _LONG_ZEROCODE_RUN:
            run = take(8) + _SHORTEST_LONG_RUN
        elif length >= _SHORT_ZEROCODE_RUN:
            run = length - _SHORT_ZEROCODE_RUN + 2
        else:
            lengths[symbol] = length
            symbol += 1
            continue
        if symbol + run > last + 1:
            raise PizError("the Huffman code table runs past its last symbol")
        symbol += run  # lengths stay 0
    return lengths, at


def _canonical_codes(lengths):
    """hufCanonicalCodeTable: codes of equal length count up with the symbol; shorter codes are
    numerically higher than longer ones (padded with zeros on the right)."""
    counts = numpy.bincount(lengths, minlength=59)[:59]
    first_code = [0] * 59
    code = 0
    for length in range(58, 0, -1):
        first_code[length] = code
        code = (code + int(counts[length])) >> 1
    codes = numpy.zeros(lengths.size, dtype=numpy.int64)
    for length in range(1, 59):
        symbols = numpy.nonzero(lengths == length)[0]
        codes[symbols] = first_code[length] + numpy.arange(symbols.size)
    return codes


def _decoding_tables(lengths, codes, first, last):
    """hufBuildDecTable: short codes (<= 14 bits) resolve in one look-up of the next 14 bits; long codes
    are listed under their 14-bit prefix."""
    short_length = numpy.zeros(1 << _DECODING_BITS, dtype=numpy.int64)
    short_symbol = numpy.zeros(1 << _DECODING_BITS, dtype=numpy.int64)
    long_codes = {}
    for symbol in range(first, last + 1):
        length, code = int(lengths[symbol]), int(codes[symbol])
        if length == 0:
            continue
        if code >> length:
            raise PizError("a Huffman code does not fit its length")
        if length > _DECODING_BITS:
            prefix = code >> (length - _DECODING_BITS)
            if short_length[prefix]:
                raise PizError("a long Huffman code shares its prefix with a short one")
            long_codes.setdefault(prefix, []).append((symbol, length, code))
        else:
            begin = code << (_DECODING_BITS - length)
            end = begin + (1 << (_DECODING_BITS - length))
            if short_length[begin:end].any() or any(begin <= prefix < end for prefix in long_codes):
                raise PizError("two Huffman codes overlap")
            short_length[begin:end] = length
            short_symbol[begin:end] = symbol
    return short_length.tolist(), short_symbol.tolist(), long_codes


def huffman_decompress(data, word_count):
    """hufUncompress: `word_count` 16-bit words from the Huffman-coded `data`."""
    if len(data) < 20:
        if word_count:
            raise PizError("the Huffman data is shorter than its header")
        return numpy.zeros(0, dtype=numpy.uint16)
    first, last, _table_length, bit_count = struct.unpack_from("<IIII", data)
    if first >= _ENCODING_SIZE or last >= _ENCODING_SIZE:
        raise PizError(f"Huffman symbol range {first}..{last} is out of bounds")
    if 20 + (bit_count + 7) // 8 > len(data):
        raise PizError("the Huffman data is cut short")
    lengths, at = _code_lengths(data, 20, first, last)
    if bit_count > 8 * (len(data) - at):
        raise PizError("the Huffman bit count exceeds the data")
    codes = _canonical_codes(lengths)
    short_length, short_symbol, long_codes = _decoding_tables(lengths, codes, first, last)
    run_symbol = last  # the last symbol codes "repeat the previous word n times" (8 more bits)

    out = []
    append, extend = out.append, out.extend
    bits, count = 0, 0
    end = at + (bit_count + 7) // 8

    def emit(symbol):
        nonlocal bits, count, at
        if symbol != run_symbol:
            append(symbol)
            return
        if count < 8:
            if at >= len(data):
                raise PizError("a run length is cut short")
            bits = (bits << 8) | data[at]
            at += 1
            count += 8
        count -= 8
        run = (bits >> count) & 0xFF
        if not out:
            raise PizError("a run repeats nothing")
        if len(out) + run > word_count:
            raise PizError("the Huffman data decodes to too many words")
        extend([out[-1]] * run)

    while at < end:
        bits = ((bits << 8) | data[at]) & 0xFFFFFFFFFFFFFFFF
        at += 1
        count += 8
        while count >= _DECODING_BITS:
            prefix = (bits >> (count - _DECODING_BITS)) & _DECODING_MASK
            length = short_length[prefix]
            if length:
                count -= length
                emit(short_symbol[prefix])
                continue
            candidates = long_codes.get(prefix)
            if not candidates:
                raise PizError("an invalid Huffman code")
            for symbol, length, code in candidates:
                while count < length and at < end:
                    bits = (bits << 8) | data[at]
                    at += 1
                    count += 8
                if count >= length and ((bits >> (count - length)) & ((1 << length) - 1)) == code:
                    count -= length
                    emit(symbol)
                    break
            else:
                raise PizError("an invalid long Huffman code")
        if len(out) > word_count:
            raise PizError("the Huffman data decodes to too many words")
    # The last short codes, in the bits left over.
    padding = (8 - bit_count) & 7
    bits >>= padding
    count -= padding
    while count > 0:
        prefix = (bits << (_DECODING_BITS - count)) & _DECODING_MASK
        length = short_length[prefix]
        if not length:
            raise PizError("an invalid Huffman code at the end")
        count -= length
        if count < 0:
            raise PizError("a Huffman code runs past the end")
        emit(short_symbol[prefix])
    if len(out) != word_count:
        raise PizError(f"the Huffman data decodes to {len(out)} words, expected {word_count}")
    return numpy.array(out, dtype=numpy.uint16)


# ---- the wavelet (ImfWav.cpp) ----

def _decode14(low, high):
    """wdec14 on arrays: the 14-bit basis without modulo arithmetic, 16-bit two's complement words."""
    ls = low.astype(numpy.int16).astype(numpy.int32)
    hs = high.astype(numpy.int16).astype(numpy.int32)
    a = ls + (hs & 1) + (hs >> 1)
    return a.astype(numpy.uint16), (a - hs).astype(numpy.uint16)


def _decode16(low, high):
    """wdec16 on arrays: the 16-bit basis, modulo 2^16."""
    m, d = low.astype(numpy.int32), high.astype(numpy.int32)
    b = (m - (d >> 1)) & 0xFFFF
    a = (d + b - (1 << 15)) & 0xFFFF
    return a.astype(numpy.uint16), b.astype(numpy.uint16)


def wavelet_decode(words, max_value):
    """wav2Decode in place on `words`, a (ny, nx) uint16 view; the 14-bit basis when every value of the
    range-compressed data is below 2^14."""
    decode = _decode14 if max_value < (1 << 14) else _decode16
    ny, nx = words.shape
    n = min(nx, ny)
    p = 1
    while p <= n:
        p <<= 1
    p >>= 1
    p2, p = p, p >> 1
    while p >= 1:
        rows, columns = (ny - p2) // p2 + 1, (nx - p2) // p2 + 1
        y_end, x_end = rows * p2, columns * p2
        top, bottom = slice(0, y_end, p2), slice(p, y_end, p2)
        left, right = slice(0, x_end, p2), slice(p, x_end, p2)
        i00, i10 = decode(words[top, left], words[bottom, left])
        i01, i11 = decode(words[top, right], words[bottom, right])
        words[top, left], words[top, right] = decode(i00, i01)
        words[bottom, left], words[bottom, right] = decode(i10, i11)
        if nx & p:  # the odd column, pairs down y
            a, b = decode(words[top, x_end], words[bottom, x_end])
            words[top, x_end], words[bottom, x_end] = a, b
        if ny & p:  # the odd line, pairs along x
            a, b = decode(words[y_end, left], words[y_end, right])
            words[y_end, left], words[y_end, right] = a, b
        p2, p = p, p >> 1


# ---- PIZ ----

def decompress(packed, channels, lines):
    """The bytes of one PIZ chunk as the scanline layout (for each line, each channel's samples):
    channels: [(bytes per sample, width)] in file order; lines: the chunk's scanline count."""
    out_bytes = sum(size * width for size, width in channels) * lines
    if len(packed) < 4:
        raise PizError("the chunk is shorter than its bitmap range")
    min_non_zero, max_non_zero = struct.unpack_from("<HH", packed)
    if max_non_zero >= _BITMAP_SIZE:
        raise PizError(f"bitmap range ends at {max_non_zero}, past {_BITMAP_SIZE - 1}")
    bitmap = numpy.zeros(_BITMAP_SIZE, dtype=numpy.uint8)
    at = 4
    if min_non_zero <= max_non_zero:
        count = max_non_zero - min_non_zero + 1
        if at + count > len(packed):
            raise PizError("the bitmap is cut short")
        bitmap[min_non_zero:max_non_zero + 1] = numpy.frombuffer(packed, numpy.uint8, count, at)
        at += count
    # reverseLutFromBitmap: the k-th value present (0 always is) is word k of the compressed range.
    present = numpy.unpackbits(bitmap, bitorder="little").astype(bool)
    present[0] = True
    lut = numpy.zeros(_USHORT_RANGE, dtype=numpy.uint16)
    values = numpy.nonzero(present)[0]
    lut[:values.size] = values
    max_value = values.size - 1
    if at + 4 > len(packed):
        raise PizError("the Huffman length is cut short")
    (huffman_bytes,) = struct.unpack_from("<I", packed, at)
    at += 4
    if at + huffman_bytes > len(packed):
        raise PizError("the Huffman data is cut short")
    words = huffman_decompress(packed[at:at + huffman_bytes], out_bytes // 2)
    # Each channel's lines are contiguous, its 16-bit words interleaved (a float is two words).
    regions, start = [], 0
    for size, width in channels:
        word_count = size // 2
        region = words[start:start + lines * width * word_count].reshape(lines, width, word_count)
        for j in range(word_count):
            wavelet_decode(region[:, :, j], max_value)
        regions.append(region.reshape(lines, width * word_count))
        start += lines * width * word_count
    planes = [lut[region] for region in regions]
    return numpy.concatenate(planes, axis=1).astype("<u2").tobytes()
