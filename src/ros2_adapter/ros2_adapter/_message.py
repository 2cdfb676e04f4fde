"""Interface lookup and message <-> dict/YAML conversion (rosidl_runtime_py's behaviour).

rosidl_runtime_py is not in the PyPI wheel set, so the small part the adapter needs is
implemented here with the same semantics and output (plus: ``uint8[]`` fields accept a string).
"""
import array
import copy
import importlib
import sys
from collections import OrderedDict

import yaml


def get_interface(identifier, kind):
    """Return the class for 'pkg/<kind>/Name' (or 'pkg/Name'); ``kind`` is 'msg' or 'srv'.

    Raises ValueError with ros2cli's wording when the type cannot be loaded.
    """
    what = 'message' if kind == 'msg' else 'service'
    parts = identifier.split('/')
    if len(parts) == 2:
        parts = [parts[0], kind, parts[1]]
    if len(parts) != 3 or not all(parts) or parts[1] != kind:
        raise ValueError(f'The passed {what} type is invalid')
    try:
        module = importlib.import_module('.'.join(parts[:2]))
        cls = getattr(module, parts[2])
    except (AttributeError, ImportError, ValueError):
        raise ValueError(f'The passed {what} type is invalid') from None
    if kind == 'srv' and not (hasattr(cls, 'Request') and hasattr(cls, 'Response')):
        raise ValueError('The passed type is not a service')
    if kind == 'msg' and not hasattr(cls, 'get_fields_and_field_types'):
        raise ValueError(f'The passed {what} type is invalid')
    return cls


# --- message -> YAML -----------------------------------------------------------------------

class _Dumper(yaml.Dumper):
    """yaml.Dumper that keeps OrderedDict field order (rosidl_runtime_py's representer)."""


def _represent_ordereddict(dumper, data):
    items = [(dumper.represent_data(k), dumper.represent_data(v)) for k, v in data.items()]
    return yaml.nodes.MappingNode('tag:yaml.org,2002:map', items)


_Dumper.add_representer(OrderedDict, _represent_ordereddict)


def message_to_ordereddict(msg, *, truncate_length=None, no_arr=False, no_str=False):
    d = OrderedDict()
    for field_name, field_type in zip(msg.get_fields_and_field_types().keys(), msg.SLOT_TYPES):
        d[field_name] = _convert_value(getattr(msg, field_name, None), field_type=field_type,
                                       truncate_length=truncate_length,
                                       no_arr=no_arr, no_str=no_str)
    return d


def _is_sequence(value):
    import numpy
    return isinstance(value, (list, tuple, array.array, numpy.ndarray))


def _abbreviate_array(value, field_type):
    from rosidl_parser import definition as d
    vt = field_type.value_type
    if isinstance(vt, d.BasicType):
        name = vt.typename
    elif isinstance(vt, d.AbstractString):
        name = 'string'
    elif isinstance(vt, d.AbstractWString):
        name = 'wstring'
    elif isinstance(vt, d.NamespacedType):
        name = '/'.join(vt.namespaced_name())
    else:
        name = 'unknown'
    if isinstance(field_type, d.Array):
        return f'<array type: {name}[{field_type.size}]>'
    if isinstance(field_type, d.BoundedSequence):
        return f'<sequence type: {name}[{field_type.maximum_size}], length: {len(value)}>'
    return f'<sequence type: {name}, length: {len(value)}>'


def _convert_value(value, *, field_type=None, truncate_length=None, no_arr=False, no_str=False):
    import numpy
    sub = dict(truncate_length=truncate_length, no_arr=no_arr, no_str=no_str)
    if isinstance(value, bytes):
        if truncate_length is not None and len(value) > truncate_length:
            return ''.join(chr(c) for c in value[:truncate_length]) + '...'
        return ''.join(chr(c) for c in value)
    if isinstance(value, str):
        if no_str:
            return f'<string length: <{len(value)}>>'
        if truncate_length is not None and len(value) > truncate_length:
            return value[:truncate_length] + '...'
        return value
    if _is_sequence(value):
        typename = tuple if isinstance(value, tuple) else list
        if no_arr and field_type is not None:
            return _abbreviate_array(value, field_type)
        if truncate_length is not None and len(value) > truncate_length:
            return typename([_convert_value(v, **sub) for v in value[:truncate_length]] + ['...'])
        return typename([_convert_value(v, **sub) for v in value])
    if isinstance(value, dict):
        return type(value)((_convert_value(k), _convert_value(v, **sub))
                           for k, v in value.items())
    if isinstance(value, numpy.number):
        return value.item()
    if isinstance(value, (bool, float, int)) or value is None:
        return value
    return message_to_ordereddict(value, **sub)  # a nested message


def message_to_yaml(msg, *, truncate_length=None, no_arr=False, no_str=False, flow_style=False):
    """YAML text of a message, byte-identical to rosidl_runtime_py.message_to_yaml."""
    return yaml.dump(
        message_to_ordereddict(msg, truncate_length=truncate_length, no_arr=no_arr,
                               no_str=no_str),
        Dumper=_Dumper, allow_unicode=True, width=sys.maxsize, default_flow_style=flow_style)


# --- dict -> message -----------------------------------------------------------------------

def _import_namespaced_type(namespaced_type):
    module = importlib.import_module('.'.join(namespaced_type.namespaces))
    return getattr(module, namespaced_type.name)


def set_message_fields(msg, values):
    """Set the fields of ``msg`` from a dict, recursively (rosidl_runtime_py semantics).

    Nested messages come from nested dicts, sequences of messages from lists of dicts;
    ``uint8[]``/``byte``-like array fields also accept a string (UTF-8 encoded) or bytes.
    Raises AttributeError for unknown fields and TypeError/ValueError for bad values.
    """
    import numpy
    from rosidl_parser.definition import AbstractNestedType, NamespacedType

    try:
        items = copy.deepcopy(values).items()
    except AttributeError:
        raise TypeError(f"Value '{values}' is expected to be a dictionary but is a "
                        f'{type(values).__name__}') from None
    slot_types = dict(zip(msg.get_fields_and_field_types().keys(), msg.SLOT_TYPES))
    for field_name, field_value in items:
        if field_name not in slot_types:
            raise AttributeError(
                f"'{type(msg).__name__}' object has no attribute '{field_name}'")
        field = getattr(msg, field_name)
        field_type = type(field)
        rosidl_type = slot_types[field_name]
        if field_type is array.array:
            if isinstance(field_value, str):
                field_value = field_value.encode('utf-8')
            value = array.array(field.typecode, field_value)
        elif field_type is numpy.ndarray:
            if isinstance(field_value, str):
                field_value = list(field_value.encode('utf-8'))
            value = numpy.array(field_value, dtype=field.dtype)
        elif type(field_value) is field_type:
            value = field_value
        else:
            try:
                value = field_type(field_value)
            except TypeError:
                value = field_type()
                set_message_fields(value, field_value)
        if isinstance(rosidl_type, AbstractNestedType) and \
                isinstance(rosidl_type.value_type, NamespacedType):
            elem_type = _import_namespaced_type(rosidl_type.value_type)
            value = list(value)
            for i, item in enumerate(value):
                if not isinstance(item, elem_type):
                    submsg = elem_type()
                    set_message_fields(submsg, item)
                    value[i] = submsg
        setattr(msg, field_name, value)

