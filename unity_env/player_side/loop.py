"""The loop of a stand-in player: a program that the trainer launches as a Unity build (or that
plays the Unity Editor) and that speaks the ML-Agents wire protocol as a Unity player does,
backed by the MuJoCo stand-in. The loop is one; a protocol is a subclass of
:class:`PlayerLoop` (:mod:`unity_env.player_side.api1`, communication API 1.x;
:mod:`unity_env.player_side.api4`, ML-Agents 0.4), and :mod:`unity_env.player_side.cli` is
the program (``reacher-standin-build``).

As a Unity player, it is the gRPC client: it connects to the trainer's port and calls
``Exchange`` with each of its messages, the answer being the trainer's next command. The
handshake is two calls: the first carries the academy (the answer: the seed), the second is
empty (the answer: the first command); then one call per step until the trainer closes (a
status other than 200), goes away, or, as the Editor, Stop is pressed (Ctrl-C or SIGTERM:
the player tells the trainer with status 400, as the Editor's Academy does, and exits).
"""

from __future__ import annotations

import logging
from typing import Any, ClassVar

import numpy as np

from unity_env.player_side.http2 import Exchange, TrainerGone
from unity_env.spec import MAX_DECISIONS
from unity_env.standin import StandinReacher

log = logging.getLogger("reacher-standin-build")


class StopPressed(Exception):
    """The Editor's Stop button (Ctrl-C or SIGTERM to ``--editor``)."""


class PlayerLoop:
    """The handshake, then one ``Exchange`` per step until the trainer closes.

    Args:
        port: the trainer's port.
        num_arms: arms in the scene.
        version: the version it reports (another one tests the trainer's answer).

    A protocol sets :attr:`METHOD` and :attr:`Message`, and gives the messages:
    :meth:`_initialization_message`, :meth:`_initialized` (the answer to it) and
    :meth:`_answer` (to each command); :meth:`_gone` and :meth:`_closed` say what it does when
    the trainer goes away or closes.
    """

    METHOD: ClassVar[str]
    Message: ClassVar[Any]
    DECISIONS = MAX_DECISIONS  # an episode's
    WAITS_FOR_TRAINER = True  # a current player waits for the trainer's port to open

    def __init__(self, port: int, num_arms: int, version: str) -> None:
        self.port = port
        self.version = version
        self.env = StandinReacher(num_arms, max_decisions=self.DECISIONS)
        self.ids = list(range(num_arms))
        self.obs = np.zeros((num_arms, self.env.obs_dim), dtype=np.float32)
        self.seed: int | None = None
        self.received = b""  # the last command's bytes

    def run(self, connect_timeout: float = 30.0) -> int:
        try:  # a current player waits for the trainer's port; a 0.4 player tries once
            exchange = Exchange(self.port, self.METHOD,
                                connect_timeout if self.WAITS_FOR_TRAINER else None)  # fmt: skip
        except TrainerGone as error:
            return self._not_connected(error)
        log.info("connected to localhost:%d", self.port)
        try:
            try:
                first = exchange(_serialized(self._initialization_message()))
            except TrainerGone as error:
                return self._not_connected(error)
            self._initialized(self.Message.FromString(first or b"").unity_input)
            message: Any = _STATUS_200  # the second, empty message of the handshake
            while True:
                try:
                    answer = exchange(_serialized(message))
                except TrainerGone as error:
                    return self._gone(error)
                if answer is None:
                    return self._gone(TrainerGone("the call ended without an answer"))
                reply = self.Message.FromString(answer)
                if reply.header.status != 200:
                    return self._closed(reply.header.status)
                self.received = answer  # the command's bytes, where its actions are read
                message = self._answer(reply.unity_input)
                if message is None:
                    return 0
        except StopPressed:
            log.info("Stop pressed: telling the trainer (status 400)")
            goodbye = self.Message()
            goodbye.header.status = 400  # what the Editor's Academy sends as Play mode ends
            try:
                exchange(goodbye.SerializeToString())
            except TrainerGone:
                pass
            return 0
        finally:
            exchange.close()

    # -- what a protocol gives -------------------------------------------------------------

    def _initialization_message(self) -> Any:
        raise NotImplementedError

    def _initialized(self, unity_input: Any) -> None:
        raise NotImplementedError

    def _answer(self, unity_input: Any) -> Any:
        """The message that answers the trainer's command (None: it said quit)."""
        raise NotImplementedError

    def _not_connected(self, error: Exception) -> int:
        log.error("no trainer listening on localhost:%d (%s)", self.port, error)
        return 1

    def _gone(self, error: Exception) -> int:
        log.info("trainer went away (%s); exiting", error)
        return 0

    def _closed(self, status: int) -> int:
        log.info("trainer closed the connection (status %d)", status)
        return 0

    # -- the simulation --------------------------------------------------------------------

    def _reset(self) -> tuple[np.ndarray, np.ndarray, bool]:
        """OnEpisodeBegin for every arm: the environment parameters are read now."""
        seed, self.seed = self.seed, None  # the trainer's seed seeds the first episode only
        self.obs = self.env.reset(seed=seed, options=self._parameter_values())
        return self.obs, np.zeros(len(self.ids), dtype=np.float32), False

    def _parameter_values(self) -> dict[str, float]:
        raise NotImplementedError


_STATUS_200 = b"\x0a\x03\x08\xc8\x01"  # a UnityMessage of either protocol: header {status: 200}


def _serialized(message: Any) -> bytes:
    """A message's bytes (it may be its bytes already: :mod:`unity_env.wire.encode`)."""
    return message if isinstance(message, bytes) else message.SerializeToString()
