"""Python 2's meaning for translated programs (engine/python2.py), in robot space.

The engine never imports this file. The sandbox compiles it like a program's own code (its loops
charge simulated time, so a helper looping over a program's data cannot stall the match; calling a
helper costs nothing, as the operator or builtin it stands for costs nothing in Python 3) and runs
it once per robot, with that robot's builtins and imports. So everything here reaches only what
the program itself could reach, and one robot's state (print's softspace) is never another's.

It leaves behind three names: HELPERS (the functions translated code calls), BUILTINS (the
robot's builtins with Python 2's range, map, round, xrange, raw_input, cmp, reduce...) and
module(name) (Python 2's view of a module that changed: string, time, sys, math, itertools,
types, operator, and the renamed ones such as Queue, StringIO or ConfigParser), or None.
"""

import collections.abc as _abc
import decimal as _decimal
import functools as _functools
import io as _io
import itertools as _itertools
import math as _math
import operator as _operator
import string as _string
import sys as _sys
import time as _time
import types as _types

_builtins = dict(__builtins__)
_range, _map, _filter, _zip, _str, _print = range, map, filter, zip, str, print
_VIEWS = (_abc.KeysView, _abc.ValuesView, _abc.ItemsView)
_INF = float("inf")


# -- numbers ----------------------------------------------------------------------------------------

def _is_int(x):
    return type(x) is int or type(x) is bool or isinstance(x, int)


def __py2_div__(a, b):
    """a / b: floors when both are integers, as Python 2 did (7/2 == 3, -7/2 == -4)."""
    if _is_int(a) and _is_int(b):
        return a // b
    return a / b


def __py2_idiv__(a, b):
    if _is_int(a) and _is_int(b):
        return a // b
    a /= b
    return a


def __py2_idiv_attr__(obj, name, value):
    setattr(obj, name, __py2_idiv__(getattr(obj, name), value))


def __py2_idiv_item__(obj, key, value):
    obj[key] = __py2_idiv__(obj[key], value)


_ROUND = _decimal.Context(prec=800, Emax=_decimal.MAX_EMAX, Emin=_decimal.MIN_EMIN)


def _round(number, ndigits=0):
    """Python 2's round(): half away from zero, on the float's exact value, and always a float."""
    x = float(number)
    ndigits = _operator.index(ndigits)
    if x != x or x in (_INF, -_INF) or ndigits > 330:
        return x
    if ndigits < -330:
        return 0.0 * x
    d = _decimal.Decimal(x).quantize(_decimal.Decimal(1).scaleb(-ndigits, _ROUND),
                                     rounding=_decimal.ROUND_HALF_UP, context=_ROUND)
    result = float(d)
    if result in (_INF, -_INF):
        raise OverflowError("rounded value too large to represent")
    return result


def _float_str(x):
    """str(x) of a float as Python 2 gave it: 12 significant digits (str(1.0/3) == '0.333333333333')."""
    if x != x:
        return "nan"
    if x in (_INF, -_INF):
        return "inf" if x > 0 else "-inf"
    text = "%.12g" % x
    if "." not in text and "e" not in text:
        text += ".0"
    return text


class _Float(float):
    """A float that %-formats with %s as Python 2 did."""

    def __str__(self):
        return _float_str(float(self))


def __py2_str__(x):
    return _float_str(x) if type(x) is float else _str(x)


def __py2_format__(fmt, args):
    """fmt % args, with floats given to %s written as Python 2 wrote them."""
    if type(fmt) is not _str:
        return fmt % args
    if type(args) is float:
        args = _Float(args)
    elif type(args) is tuple:
        args = tuple([_Float(a) if type(a) is float else a for a in args])
    elif type(args) is dict:
        args = {k: (_Float(v) if type(v) is float else v) for k, v in args.items()}
    return fmt % args


def _oct(x):
    x = _operator.index(x)
    if x == 0:
        return "0"
    return ("-0" if x < 0 else "0") + format(abs(x), "o")


def _cmp(a, b):
    return (a > b) - (a < b)


# -- containers -------------------------------------------------------------------------------------

def _int_arg(x):
    # Python 2's range() took a float, truncating it (with a DeprecationWarning).
    return int(x) if type(x) is float else x


def _py2_range(*args):
    return list(_range(*_map(_int_arg, args)))


def _xrange(*args):
    return _range(*_map(_int_arg, args))


def _py2_map(function, *iterables):
    if not iterables:
        raise TypeError("map() requires at least two args")
    if len(iterables) == 1:
        if function is None:
            return list(iterables[0])
        return list(_map(function, iterables[0]))
    rows = _itertools.zip_longest(*iterables)
    if function is None:
        return list(rows)
    return list(_itertools.starmap(function, rows))


def _py2_filter(function, iterable):
    kept = _filter(function, iterable)
    if type(iterable) is _str:
        return "".join(kept)
    if type(iterable) is tuple:
        return tuple(kept)
    return list(kept)


def _py2_zip(*iterables):
    return list(_zip(*iterables))


def _key(cmp, key):
    if cmp is None:
        return key
    by_cmp = _functools.cmp_to_key(cmp)
    if key is None:
        return by_cmp
    return lambda item: by_cmp(key(item))


def _py2_sorted(iterable, cmp=None, key=None, reverse=False):
    return sorted(iterable, key=_key(cmp, key), reverse=reverse)


def __py2_sort__(items, cmp=None, key=None, reverse=False):
    if isinstance(items, list):
        return items.sort(key=_key(cmp, key), reverse=reverse)
    return items.sort(cmp, key, reverse)


def __py2_listed__(result):
    """d.keys(), d.values(), d.items(): lists, as in Python 2 (the method itself ran as written)."""
    return list(result) if isinstance(result, _VIEWS) else result


def __py2_iter_method__(obj, name):
    own = getattr(type(obj), name, None)
    if own is not None:
        return getattr(obj, name)()
    return iter(getattr(obj, name[4:])())


def __py2_view_method__(obj, name):
    own = getattr(type(obj), name, None)
    if own is not None:
        return getattr(obj, name)()
    return getattr(obj, name[4:])()


def __py2_has_key__(obj, key):
    own = getattr(type(obj), "has_key", None)
    if own is not None:
        return obj.has_key(key)
    return key in obj


def __py2_next__(obj):
    own = getattr(type(obj), "next", None)
    if own is not None:
        return obj.next()
    return next(obj)


def __py2_message__(obj):
    """e.message: Python 2's BaseException had it (its only argument, or '')."""
    try:
        return obj.message
    except AttributeError:
        if isinstance(obj, BaseException):
            return obj.args[0] if len(obj.args) == 1 else ""
        raise


def __py2_cmp_methods__(names):
    """Rich comparisons from a class's __cmp__, for the names the class lacks."""
    ops = {"__lt__": _operator.lt, "__le__": _operator.le, "__gt__": _operator.gt, "__ge__": _operator.ge,
           "__eq__": _operator.eq, "__ne__": _operator.ne}
    made = []
    for name in names.split():
        test = ops[name]

        def method(self, other, test=test):
            result = self.__cmp__(other)
            if result is NotImplemented:
                return NotImplemented
            return test(result, 0)

        method.__name__ = name
        made.append(method)
    return tuple(made)


# -- input and output -------------------------------------------------------------------------------

_softspace = {}   # file -> whether the next print item is preceded by a space


def __py2_print__(file, comma, *items):
    """The print statement: items separated by one space unless the last one written ended with
    a newline or tab (Python 2's softspace), a newline unless it ended with a comma."""
    if file is None:
        file = _sys.stdout
    soft = _softspace.get(id(file), False)
    parts = []
    for item in items:
        if soft:
            parts.append(" ")
        if type(item) is _str:
            parts.append(item)
            soft = not item or not item[-1].isspace() or item[-1] == " "
        else:
            parts.append(__py2_str__(item))
            soft = True
    if not comma:
        parts.append("\n")
        soft = False
    _softspace[id(file)] = soft
    _print("".join(parts), end="", file=file)


def _print_function(*args, sep=" ", end="\n", file=None, flush=False):
    """print() after `from __future__ import print_function`: floats as Python 2 wrote them."""
    _softspace[id(_sys.stdout if file is None else file)] = False
    _print(*[_float_str(a) if type(a) is float else a for a in args], sep=sep, end=end, file=file, flush=flush)


def _raw_input(prompt=""):
    if prompt:
        _print(prompt, end="")
    raise EOFError("EOF when reading a line (a robot has no keyboard)")


def _apply(function, args=(), kwargs=None):
    return function(*args, **(kwargs or {}))


HELPERS = {name: value for name, value in list(globals().items()) if name.startswith("__py2_")}

BUILTINS = dict(_builtins)
BUILTINS.update(
    range=_py2_range, xrange=_xrange, map=_py2_map, filter=_py2_filter, zip=_py2_zip, round=_round,
    sorted=_py2_sorted, cmp=_cmp, reduce=_functools.reduce, oct=_oct, raw_input=_raw_input,
    input=_raw_input, unicode=_str, basestring=(_str, bytes), long=int, unichr=chr, apply=_apply,
    buffer=memoryview, intern=_sys.intern, file=_builtins["open"], StandardError=Exception,
    print=_print_function,
)


# -- modules ----------------------------------------------------------------------------------------

def _view(name, base, **changes):
    view = _types.ModuleType(name, getattr(base, "__doc__", None))
    view.__dict__.update({k: v for k, v in vars(base).items() if not k.startswith("__")})
    view.__dict__.update(changes)
    return view


def _maketrans(frm, to):
    if len(frm) != len(to):
        raise ValueError("maketrans arguments must have same length")
    table = [chr(i) for i in _range(256)]
    for a, b in _zip(frm, to):
        table[ord(a)] = b
    return "".join(table)


def _string_view():
    def atoi(s, base=10):
        return int(s, base)

    def split(s, sep=None, maxsplit=-1):
        return s.split(sep, maxsplit)

    def join(words, sep=" "):
        return sep.join(words)

    def replace(s, old, new, maxreplace=-1):
        return s.replace(old, new, maxreplace)

    return _view("string", _string, letters=_string.ascii_letters, lowercase=_string.ascii_lowercase,
                 uppercase=_string.ascii_uppercase, maketrans=_maketrans, atoi=atoi, atol=atoi, atof=float,
                 split=split, splitfields=split, join=join, joinfields=join, replace=replace,
                 upper=_str.upper, lower=_str.lower, strip=_str.strip, lstrip=_str.lstrip, rstrip=_str.rstrip,
                 find=_str.find, rfind=_str.rfind, index=_str.index, rindex=_str.rindex, count=_str.count,
                 zfill=_str.zfill, capitalize=_str.capitalize, swapcase=_str.swapcase, ljust=_str.ljust,
                 rjust=_str.rjust, center=_str.center)


def _sys_view():
    # The robot's own `sys` type (engine/process.py): sys.stdout & co. assigned here are its own.
    view = type(_sys)("sys", _sys.__doc__)
    view.maxint = _sys.maxsize
    view.exc_clear = lambda: None
    view.__getattr__ = lambda name: getattr(_sys, name)
    return view


def _math_view():
    def floor(x):
        x = float(x)
        return x if x != x or x in (_INF, -_INF) else float(_math.floor(x))

    def ceil(x):
        x = float(x)
        return x if x != x or x in (_INF, -_INF) else float(_math.ceil(x))

    return _view("math", _math, floor=floor, ceil=ceil)


def _types_view():
    return _view("types", _types, StringType=_str, UnicodeType=_str, StringTypes=(_str,), IntType=int,
                 LongType=int, FloatType=float, BooleanType=bool, ComplexType=complex, ListType=list,
                 TupleType=tuple, DictType=dict, DictionaryType=dict, NoneType=type(None), ObjectType=object,
                 TypeType=type, FileType=_io.IOBase, SliceType=slice, XRangeType=_range)


def _renamed(new):
    return lambda: __import__(new, fromlist=["*"])


def _stringio():
    return _view("StringIO", _types.ModuleType("StringIO"), StringIO=_io.StringIO)


def _builtin_view():
    view = _types.ModuleType("__builtin__")
    view.__dict__.update(BUILTINS)
    return view


_MODULES = {
    "string": _string_view,
    "time": lambda: _view("time", _time, clock=_time.process_time),
    "sys": _sys_view,
    "math": _math_view,
    "itertools": lambda: _view("itertools", _itertools, izip=_zip, imap=_map, ifilter=_filter,
                               ifilterfalse=_itertools.filterfalse, izip_longest=_itertools.zip_longest),
    "types": _types_view,
    "operator": lambda: _view("operator", _operator, div=__py2_div__, idiv=__py2_idiv__, isCallable=callable,
                              sequenceIncludes=_operator.contains),
    "StringIO": _stringio,
    "cStringIO": _stringio,
    "__builtin__": _builtin_view,
    "exceptions": _renamed("builtins"),
    "Queue": _renamed("queue"),
    "ConfigParser": _renamed("configparser"),
    "cPickle": _renamed("pickle"),
    "copy_reg": _renamed("copyreg"),
    "SocketServer": _renamed("socketserver"),
    "Tkinter": _renamed("tkinter"),
    "repr": _renamed("reprlib"),
    "thread": _renamed("_thread"),
    "httplib": _renamed("http.client"),
    "urlparse": _renamed("urllib.parse"),
    "urllib2": _renamed("urllib.request"),
    "HTMLParser": _renamed("html.parser"),
    "htmlentitydefs": _renamed("html.entities"),
    "cookielib": _renamed("http.cookiejar"),
    "UserDict": lambda: _view("UserDict", _types.ModuleType("UserDict"), UserDict=__import__("collections").UserDict,
                              IterableUserDict=__import__("collections").UserDict, DictMixin=_abc.MutableMapping),
}
_made = {}


def module(name):
    """Python 2's view of module `name` (made once per robot), or None if it did not change."""
    if name not in _MODULES:
        return None
    if name not in _made:
        _made[name] = _MODULES[name]()
    return _made[name]
