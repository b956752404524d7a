"""ATCNN input mapping: the adaptive (mirror) mechanism and the normalisation (MODEL.md §6.2-6.3).

An ATCNN input has ``M = 100`` user slots of ``A + 1 = 18`` values each. Slot 0 holds the
target UE; the ``M - 1`` condition slots hold the other ``N - 1`` UEs in index order after
the target, repeated ``q = (M-1) // (N-1)`` times plus the first ``r = (M-1) % (N-1)`` once
more. Each repeated UE's data rate is split over its copies (the first ``r`` condition UEs
appear ``q + 1`` times, the others ``q`` times), so the mirrored network carries the same
total demand. Condition slot ``1 + k`` therefore holds condition UE ``k mod (N-1)``.

Snapshots are stored unmirrored; :class:`SlotTables` turns (snapshot, target) pairs into
row indices and rate divisors so batches are built with one gather.
"""

import functools

import numpy as np

from hlwnet_ros.errors import ConfigError

#: Number of user slots of the ATCNN input (the authors' M for 16 LiFi APs).
N_SLOTS = 100
#: SNR normalisation bounds, dB: (SNR - min) / (max - min); WiFi may exceed 1 (up to 70 dB).
SNR_MIN_DB = -20.0
SNR_MAX_DB = 60.0
#: Rate normalisation: log10(R) / log10(RATE_MAX_MBPS), R in Mbps.
RATE_MAX_MBPS = 1000.0


def check_ues(n_ues: int, n_slots: int = N_SLOTS) -> None:
    """Raise :class:`ConfigError` unless ``2 <= n_ues <= n_slots`` (the mirror's range)."""
    if not 2 <= n_ues <= n_slots:
        raise ConfigError(f'ues = {n_ues} is out of range for ATCNN: the mirror mapping needs '
                          f'2 <= ues <= {n_slots}')


def normalise_snr(sinr_db):
    """Map clipped SINR in dB to ATCNN inputs: (SINR + 20) / 80."""
    return (np.asarray(sinr_db, dtype=np.float32) - np.float32(SNR_MIN_DB)) \
        / np.float32(SNR_MAX_DB - SNR_MIN_DB)


def normalise_rate(rates_mbps):
    """Map data rates in Mbps to ATCNN inputs: log10(R) / 3."""
    return np.log10(np.asarray(rates_mbps, dtype=np.float32)) / np.float32(np.log10(RATE_MAX_MBPS))


def slot_users(n_ues: int, target: int, n_slots: int = N_SLOTS) -> np.ndarray:
    """User index held by each of the ``n_slots`` slots for ``target`` (slot 0 = target)."""
    check_ues(n_ues, n_slots)
    cond = np.arange(n_slots - 1) % (n_ues - 1)
    return np.concatenate(([target], cond + (cond >= target))).astype(np.int64)


def rate_divisors(n_ues: int, n_slots: int = N_SLOTS) -> np.ndarray:
    """How many copies share each slot's data rate (1 for the target slot)."""
    check_ues(n_ues, n_slots)
    q, r = divmod(n_slots - 1, n_ues - 1)
    cond = np.arange(n_slots - 1) % (n_ues - 1)
    return np.concatenate(([1.0], np.where(cond < r, q + 1.0, float(q)))).astype(np.float32)


def mirror_input(sinr_db, rates_mbps, target: int, n_slots: int = N_SLOTS) -> np.ndarray:
    """Normalised mirrored input of one target UE, shape ``(n_slots, A + 1)`` float32.

    Args:
        sinr_db: (N, A) clipped SINR of every UE to every AP, dB.
        rates_mbps: (N,) data-rate requirements, Mbps.
        target: index of the deciding UE.
        n_slots: M, the number of user slots.
    """
    sinr_db = np.asarray(sinr_db)
    users = slot_users(len(sinr_db), target, n_slots)
    rates = np.asarray(rates_mbps, dtype=np.float32)[users] / rate_divisors(len(sinr_db), n_slots)
    return np.concatenate([normalise_snr(sinr_db[users]), normalise_rate(rates)[:, None]], axis=1)


class SlotTables:
    """Precomputed slot maps for every ``N`` in 2..M, for fast batched mirroring.

    ``users[N, t]`` is :func:`slot_users` (N, t) and ``divisors[N]`` is :func:`rate_divisors`
    (N); rows for unused ``N`` / ``t`` are zero.
    """

    def __init__(self, n_slots: int = N_SLOTS):
        self.n_slots = n_slots
        self.users = np.zeros((n_slots + 1, n_slots, n_slots), dtype=np.int16)
        self.divisors = np.ones((n_slots + 1, n_slots), dtype=np.float32)
        for n in range(2, n_slots + 1):
            for t in range(n):
                self.users[n, t] = slot_users(n, t, n_slots)
            self.divisors[n] = rate_divisors(n, n_slots)

    def gather_index(self, offsets, n_ues, targets):
        """Global row index and rate divisor of every slot of a batch of samples.

        Args:
            offsets: (B,) first row of each sample's snapshot in the concatenated arrays.
            n_ues: (B,) UE count of each sample's snapshot.
            targets: (B,) target UE within its snapshot.

        Returns:
            ``(rows (B, M) int64, divisors (B, M) float32)``.
        """
        n_ues = np.asarray(n_ues, dtype=np.int64)
        rows = np.asarray(offsets, dtype=np.int64)[:, None] + self.users[n_ues, targets]
        return rows, self.divisors[n_ues]

    def build(self, snr_n, rates_mbps, offsets, n_ues, targets) -> np.ndarray:
        """Normalised mirrored inputs of a batch, shape ``(B, M, A + 1)`` float32.

        Args:
            snr_n: (rows, A) normalised SNR of all stored UEs (see :func:`normalise_snr`).
            rates_mbps: (rows,) raw data rates, Mbps.
            offsets: (B,) see :meth:`gather_index`.
            n_ues: (B,) see :meth:`gather_index`.
            targets: (B,) see :meth:`gather_index`.
        """
        rows, div = self.gather_index(offsets, n_ues, targets)
        return self.features(snr_n, rates_mbps, rows, div)

    @staticmethod
    def features(snr_n, rates_mbps, rows, divisors) -> np.ndarray:
        """Normalised inputs (B, M, A + 1) of gathered ``rows`` with rate ``divisors``."""
        rate_n = normalise_rate(np.asarray(rates_mbps, dtype=np.float32)[rows] / divisors)
        return np.concatenate([snr_n[rows], rate_n[..., None]], axis=-1)


def shuffle_conditions(rows, n_ues, rng) -> np.ndarray:
    """Relabel the condition UEs of each sample in a random order (training augmentation).

    UE indices are arbitrary, so every order of the other UEs is an equally valid snapshot;
    the target stays in slot 0 and the rate split still follows the (new) order.

    Args:
        rows: (B, M) slot rows from :meth:`SlotTables.gather_index` (not modified).
        n_ues: (B,) UE counts.
        rng: the generator drawing the orders.
    """
    n_cond = np.asarray(n_ues)[:, None] - 1
    positions = np.arange(rows.shape[1] - 1)[None, :]
    keys = rng.random((len(rows), rows.shape[1] - 1))
    keys[positions >= n_cond] = 2.0  # unused positions sort last
    perm = np.argsort(keys, axis=1)
    picked = np.take_along_axis(perm, positions % n_cond, axis=1)
    out = rows.copy()
    out[:, 1:] = np.take_along_axis(rows[:, 1:], picked, axis=1)
    return out


@functools.lru_cache(maxsize=None)
def slot_tables(n_slots: int = N_SLOTS) -> SlotTables:
    """The shared (cached) :class:`SlotTables` for ``n_slots``."""
    return SlotTables(n_slots)


def mirror_all(sinr_db, rates_mbps, n_slots: int = N_SLOTS) -> np.ndarray:
    """Mirrored inputs of every UE of one snapshot as target, shape ``(N, M, A + 1)``."""
    n = len(sinr_db)
    check_ues(n, n_slots)
    return slot_tables(n_slots).build(normalise_snr(sinr_db), rates_mbps, np.zeros(n, np.int64),
                                      np.full(n, n), np.arange(n))
