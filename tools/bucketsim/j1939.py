"""bucketd's J1939 service frames (docs/j1939.md): the address claim,
requests, the BAM transport, the NACK, DM1/DM2 and the identification.
They carry no rolling counter and are not messages of dbc/bucketd.dbc;
readers of bucketd's outputs set them apart by their PGN."""

PGN_ACK = 0xE800
PGN_REQUEST = 0xEA00
PGN_TP_DT = 0xEB00
PGN_TP_CM = 0xEC00
PGN_ADDRESS_CLAIM = 0xEE00
PGN_DM1 = 0xFECA
PGN_DM2 = 0xFECB
PGN_SOFT_ID = 0xFEDA
PGN_ECU_ID = 0xFDC5

SERVICE = {PGN_ACK, PGN_REQUEST, PGN_TP_DT, PGN_TP_CM, PGN_ADDRESS_CLAIM, PGN_DM1, PGN_DM2,
	   PGN_SOFT_ID, PGN_ECU_ID}

ADDR_NULL = 0xFE
ADDR_GLOBAL = 0xFF


def pgn(ident):
	"""The PGN of a 29-bit identifier: EDP, DP, PF and, for PDU2 (PF >=
	240), PS; PDU1's PS is a destination address."""
	p = (ident >> 8) & 0x3FFFF
	return p & ~0xFF if ((ident >> 16) & 0xFF) < 240 else p


def sa(ident):
	return ident & 0xFF


def is_service(ident, extended=True):
	"""A J1939 service frame (of bucketd's or another ECU's)."""
	return bool(extended) and pgn(ident) in SERVICE


def claim_frame(name, addr, prio=6):
	"""(identifier, data) of an Address Claimed from addr (Cannot Claim
	from ADDR_NULL) for the 64-bit NAME."""
	return (prio << 26) | (PGN_ADDRESS_CLAIM << 8) | (ADDR_GLOBAL << 8) | addr, \
		name.to_bytes(8, "little")


def request_frame(requested, src, dst=ADDR_GLOBAL, prio=6):
	"""(identifier, data) of a Request for PGN requested."""
	return (prio << 26) | (PGN_REQUEST << 8) | (dst << 8) | src, requested.to_bytes(3, "little")


def dm_codes(data):
	"""The (SPN, FMI, occurrence count) of a DM1/DM2 payload; none for the
	'no code' entry (SPN 0, FMI 0)."""
	out = []
	for i in range(2, len(data) - 3, 4):
		b = data[i:i + 4]
		spn = b[0] | b[1] << 8 | (b[2] >> 5) << 16
		fmi = b[2] & 0x1F
		if spn == 0 and fmi == 0:
			continue
		if b == b"\xff\xff\xff\xff":
			continue
		out.append((spn, fmi, b[3] & 0x7F))
	return out
