"""habitat-lab 0.1.7's VectorEnv, in process: N environments, each on a
thread of its own (agnav renders with the GIL released, so the threads'
renders run in parallel; Python's own work in them does not). The calls and
their results are habitat-lab's: ``reset``, ``reset_at``, ``step(list)``,
``step_at``, ``async_step``/``wait_step``, ``call``, ``call_at``,
``current_episodes``, ``count_episodes``, ``episode_over``, ``get_metrics``,
``num_envs``, ``number_of_episodes``, ``observation_spaces``,
``action_spaces``, ``pause_at``, ``resume_all``, ``close``. An exception in an
environment is raised in the caller.
"""
from __future__ import annotations

import queue
import threading
from typing import Any, Callable, Dict, List, Optional, Sequence, Tuple, Union

import numpy as np

from .vlnce import Env, RLEnv

_STEP, _RESET, _CALL, _COUNT, _CLOSE = "step", "reset", "call", "count_episodes", "close"


def _make_env_fn(config: Any, dataset: Any = None, rank: int = 0) -> Env:
    """habitat-lab's default: an Env of the config, seeded SEED + rank."""
    env = Env(config=config, dataset=dataset)
    env.seed(env._config.SEED + rank)
    return env


class _Worker:
    """One environment on its own thread: commands in, (ok, result) out."""

    def __init__(self, make_env_fn: Callable[..., Any], args: Tuple[Any, ...],
                 auto_reset_done: bool) -> None:
        self.commands: "queue.Queue[Tuple[str, Any]]" = queue.Queue()
        self.results: "queue.Queue[Tuple[bool, Any]]" = queue.Queue()
        self.waiting = False
        self._auto_reset_done = auto_reset_done
        self.thread = threading.Thread(target=self._run, args=(make_env_fn, args), daemon=True)
        self.thread.start()
        ok, err = self.results.get()  # the environment is made (or failed)
        if not ok:
            raise err

    def _run(self, make_env_fn: Callable[..., Any], args: Tuple[Any, ...]) -> None:
        try:
            env = make_env_fn(*args)
        except BaseException as exc:  # noqa: BLE001 - raised in the caller
            self.results.put((False, exc))
            return
        self.results.put((True, None))
        while True:
            command, data = self.commands.get()
            if command == _CLOSE:
                env.close()
                self.results.put((True, None))
                return
            try:
                self.results.put((True, self._do(env, command, data)))
            except BaseException as exc:  # noqa: BLE001 - raised in the caller
                self.results.put((False, exc))

    def _do(self, env: Any, command: str, data: Any) -> Any:
        if command == _STEP:
            if isinstance(env, RLEnv):
                observations, reward, done, info = env.step(**data)
                if self._auto_reset_done and done:
                    observations = env.reset()
                return observations, reward, done, info
            observations = env.step(**data)
            if self._auto_reset_done and env.episode_over:
                observations = env.reset()
            return observations
        if command == _RESET:
            return env.reset()
        if command == _COUNT:
            return len(env.episodes)
        name, args = data
        target = getattr(env, name)
        return target(**(args or {})) if (args or callable(target)) else target

    def send(self, command: str, data: Any = None) -> None:
        if self.waiting:
            raise RuntimeError("Tried to write to an environment whose last result was not read")
        self.commands.put((command, data))
        self.waiting = True

    def receive(self) -> Any:
        if not self.waiting:
            raise RuntimeError("Tried to read from an environment with nothing waiting to be read")
        ok, result = self.results.get()
        self.waiting = False
        if not ok:
            raise result
        return result


class VectorEnv:
    """habitat-lab's VectorEnv on threads: ``VectorEnv(make_env_fn,
    env_fn_args, auto_reset_done=True)``; ``env_fn_args`` holds one tuple of
    make_env_fn's arguments per environment (default make_env_fn: (config,
    dataset=None, rank=0) -> Env). multiprocessing_start_method and
    workers_ignore_signals are accepted and mean nothing (no processes)."""

    def __init__(self, make_env_fn: Callable[..., Union[Env, RLEnv]] = _make_env_fn,
                 env_fn_args: Optional[Sequence[Tuple[Any, ...]]] = None,
                 auto_reset_done: bool = True, multiprocessing_start_method: str = "forkserver",
                 workers_ignore_signals: bool = False) -> None:
        self._is_closed = True
        assert env_fn_args is not None and len(env_fn_args) > 0, (
            "number of environments to be created should be greater than 0")
        assert multiprocessing_start_method in ("forkserver", "spawn", "fork"), (
            f"multiprocessing_start_method must be forkserver, spawn or fork, got "
            f"{multiprocessing_start_method!r}")
        self._workers: List[_Worker] = []
        try:
            for args in env_fn_args:
                self._workers.append(_Worker(make_env_fn, tuple(args), auto_reset_done))
        except BaseException:
            self._is_closed = False
            self.close()
            raise
        self._num_envs = len(self._workers)
        self._paused: List[Tuple[int, _Worker]] = []
        self._is_closed = False
        self.observation_spaces = self._all(_CALL, ("observation_space", None))
        self.action_spaces = self._all(_CALL, ("action_space", None))
        self.number_of_episodes = self._all(_CALL, ("number_of_episodes", None))

    @property
    def num_envs(self) -> int:
        """The environments not paused."""
        return self._num_envs - len(self._paused)

    def _all(self, command: str, data: Any = None) -> List[Any]:
        for w in self._workers:
            w.send(command, data)
        return [w.receive() for w in self._workers]

    def current_episodes(self) -> List[Any]:
        """Each environment's current episode."""
        return self._all(_CALL, ("current_episode", None))

    def count_episodes(self) -> List[int]:
        """Each environment's number of episodes."""
        return self._all(_COUNT)

    def episode_over(self) -> List[bool]:
        """Each environment's episode_over."""
        return self._all(_CALL, ("episode_over", None))

    def get_metrics(self) -> List[Any]:
        """Each environment's get_metrics()."""
        return self._all(_CALL, ("get_metrics", None))

    def reset(self) -> List[Any]:
        """Resets every environment; their first observations."""
        return self._all(_RESET)

    def reset_at(self, index_env: int) -> List[Any]:
        """Resets one environment; [its observations]."""
        self._workers[index_env].send(_RESET)
        return [self._workers[index_env].receive()]

    def async_step_at(self, index_env: int, action: Union[int, str, Dict[str, Any]]) -> None:
        """Starts a step: an id or name, or the keyword arguments of the env's
        step ({"action": ...})."""
        if isinstance(action, (int, np.integer, str)):
            action = {"action": {"action": action}}
        self._workers[index_env].send(_STEP, action)

    def wait_step_at(self, index_env: int) -> Any:
        """The result of one environment's step."""
        return self._workers[index_env].receive()

    def step_at(self, index_env: int, action: Union[int, str, Dict[str, Any]]) -> Any:
        """One environment's step."""
        self.async_step_at(index_env, action)
        return self.wait_step_at(index_env)

    def async_step(self, data: List[Union[int, str, Dict[str, Any]]]) -> None:
        """Starts a step of each environment (data: one action each)."""
        if len(data) != self.num_envs:
            raise ValueError(f"step takes one action per environment ({self.num_envs}), "
                             f"got {len(data)}")
        for index_env, action in enumerate(data):
            self.async_step_at(index_env, action)

    def wait_step(self) -> List[Any]:
        """The results of every environment's step, in order."""
        return [self.wait_step_at(i) for i in range(self.num_envs)]

    def step(self, data: List[Union[int, str, Dict[str, Any]]]) -> List[Any]:
        """A step of each environment, run in parallel; their results."""
        self.async_step(data)
        return self.wait_step()

    def call_at(self, index: int, function_name: str,
                function_args: Optional[Dict[str, Any]] = None) -> Any:
        """Calls a method (or reads an attribute) of one environment."""
        self._workers[index].send(_CALL, (function_name, function_args))
        return self._workers[index].receive()

    def call(self, function_names: List[str],
             function_args_list: Optional[List[Any]] = None) -> List[Any]:
        """Calls function_names[i] on environment i, in parallel."""
        if function_args_list is None:
            function_args_list = [None] * len(function_names)
        assert len(function_names) == len(function_args_list)
        for w, call in zip(self._workers, zip(function_names, function_args_list)):
            w.send(_CALL, call)
        return [w.receive() for w in self._workers[:len(function_names)]]

    def pause_at(self, index: int) -> None:
        """Takes an environment out of the vector (later indices shift down)."""
        if self._workers[index].waiting:
            self._workers[index].receive()
        self._paused.append((index, self._workers.pop(index)))

    def resume_all(self) -> None:
        """Puts the paused environments back where they were."""
        for index, worker in reversed(self._paused):
            self._workers.insert(index, worker)
        self._paused = []

    def close(self) -> None:
        """Closes every environment (paused ones too) and joins the threads."""
        if self._is_closed:
            return
        workers = self._workers + [w for _, w in self._paused]
        for w in workers:
            if w.waiting:
                try:
                    w.receive()
                except BaseException:  # noqa: BLE001 - closing anyway
                    pass
            w.commands.put((_CLOSE, None))
        for w in workers:
            w.thread.join()
        self._is_closed = True

    def __del__(self) -> None:
        try:
            self.close()
        except Exception:  # noqa: BLE001 - interpreter shutdown
            pass

    def __enter__(self) -> "VectorEnv":
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()


ThreadedVectorEnv = VectorEnv  # habitat-lab's in-thread variant is the same here
