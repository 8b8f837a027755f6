"""The study storages' guard on Optuna's private APIs (fabgen/tune/storage.py): an Optuna outside the tested
major versions is refused with the versions to install, before any storage is opened."""

from __future__ import annotations

import optuna
import pytest

from fabgen.tune.storage import OPTUNA_VERSIONS, StudyError, check_optuna, open_storage, storage_url


def test_the_installed_optuna_is_supported():
    check_optuna()
    first, last = OPTUNA_VERSIONS
    assert first <= int(optuna.__version__.split(".")[0]) <= last


@pytest.mark.parametrize("version", ["2.10.1", "6.0.0", "not-a-version"])
def test_an_unsupported_optuna_is_refused_with_the_fix(version):
    first, last = OPTUNA_VERSIONS
    with pytest.raises(StudyError, match=rf"Optuna internals of Optuna {first}\.x to {last}\.x; this is Optuna "
                                         rf"{version}: install one of those \(pip install 'optuna>={first},<{last + 1}'\)"):
        check_optuna(version)


def test_no_storage_opens_on_an_unsupported_optuna(tmp_path, monkeypatch):
    monkeypatch.setattr(optuna, "__version__", "9.0.0")
    with pytest.raises(StudyError, match="this is Optuna 9.0.0"):
        open_storage(storage_url(tmp_path / "s.journal"))
    assert not (tmp_path / "s.journal").exists()
