#pragma once
// A run's state as named arrays: what a checkpoint holds (the io room's checkpoint_h5 writes it to
// HDF5 and reads it back). The simulation and every sink with state between frames put their
// arrays here under names of their own ("simulation/particles/position", "fragments/labels"), so
// restarting is generic: nothing but the owner knows what its arrays mean. Values are stored
// bit for bit, which is what makes a continued run identical to an uninterrupted one.
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <map>
#include <string>
#include <type_traits>
#include <vector>

#include "agglo/types.hpp"

namespace agglo {

struct StateArray {
  enum class Type : std::uint8_t { f64, i64, u64, u32, i32, u8 };
  Type type = Type::f64;
  std::size_t rows = 0, cols = 1;  // a Vec3 array is rows x 3
  std::vector<unsigned char> bytes;
};

[[nodiscard]] inline std::size_t element_size(StateArray::Type t) {
  switch (t) {
    case StateArray::Type::f64:
    case StateArray::Type::i64:
    case StateArray::Type::u64: return 8;
    case StateArray::Type::u32:
    case StateArray::Type::i32: return 4;
    case StateArray::Type::u8: return 1;
  }
  return 1;
}

namespace detail {
// the array type of T; an enum is stored as its underlying integer
template <class T> struct StateType {
  static_assert(std::is_enum_v<T>, "a state array holds numbers or enums");
  static constexpr StateArray::Type type = StateType<std::underlying_type_t<T>>::type;
};
template <> struct StateType<double> { static constexpr StateArray::Type type = StateArray::Type::f64; };
template <> struct StateType<std::int64_t> { static constexpr StateArray::Type type = StateArray::Type::i64; };
template <> struct StateType<std::uint64_t> { static constexpr StateArray::Type type = StateArray::Type::u64; };
template <> struct StateType<std::uint32_t> { static constexpr StateArray::Type type = StateArray::Type::u32; };
template <> struct StateType<std::int32_t> { static constexpr StateArray::Type type = StateArray::Type::i32; };
template <> struct StateType<std::uint8_t> { static constexpr StateArray::Type type = StateArray::Type::u8; };
}  // namespace detail

class StateArchive {
 public:
  template <class T> void put(const std::string& name, const std::vector<T>& values) {
    StateArray a;
    a.type = detail::StateType<T>::type;
    a.rows = values.size();
    a.bytes.resize(values.size() * sizeof(T));
    if (!values.empty()) std::memcpy(a.bytes.data(), values.data(), a.bytes.size());
    arrays_[name] = std::move(a);
  }
  void put(const std::string& name, const std::vector<Vec3>& values) {
    StateArray a;
    a.type = StateArray::Type::f64;
    a.rows = values.size();
    a.cols = 3;
    a.bytes.resize(values.size() * 3 * sizeof(double));
    for (std::size_t i = 0; i < values.size(); ++i) std::memcpy(a.bytes.data() + 24 * i, values[i].data(), 24);
    arrays_[name] = std::move(a);
  }
  template <class T> void put_scalar(const std::string& name, T value) { put(name, std::vector<T>{value}); }
  void put_scalar(const std::string& name, const Vec3& value) { put(name, std::vector<Vec3>{value}); }
  void put_string(const std::string& name, const std::string& value) {
    put(name, std::vector<std::uint8_t>(value.begin(), value.end()));
  }
  void set(const std::string& name, StateArray array) { arrays_[name] = std::move(array); }

  [[nodiscard]] bool has(const std::string& name) const { return arrays_.count(name) != 0; }
  [[nodiscard]] const std::map<std::string, StateArray>& arrays() const { return arrays_; }

  // Throws InputError naming the array when it is missing or of another type or width.
  template <class T> void get(const std::string& name, std::vector<T>& out) const {
    const StateArray& a = find(name, detail::StateType<T>::type, 1);
    out.resize(a.rows);
    if (a.rows) std::memcpy(out.data(), a.bytes.data(), a.bytes.size());
  }
  void get(const std::string& name, std::vector<Vec3>& out) const {
    const StateArray& a = find(name, StateArray::Type::f64, 3);
    out.resize(a.rows);
    for (std::size_t i = 0; i < a.rows; ++i) std::memcpy(out[i].data(), a.bytes.data() + 24 * i, 24);
  }
  template <class T> [[nodiscard]] T scalar(const std::string& name) const {
    std::vector<T> v;
    get(name, v);
    if (v.size() != 1) throw InputError("checkpoint: " + name + " holds " + std::to_string(v.size()) + " values, not one");
    return v[0];
  }
  [[nodiscard]] std::string string(const std::string& name) const {
    std::vector<std::uint8_t> v;
    get(name, v);
    return {v.begin(), v.end()};
  }
  [[nodiscard]] Vec3 vec3(const std::string& name) const {
    std::vector<Vec3> v;
    get(name, v);
    if (v.size() != 1) throw InputError("checkpoint: " + name + " holds " + std::to_string(v.size()) + " vectors, not one");
    return v[0];
  }

 private:
  [[nodiscard]] const StateArray& find(const std::string& name, StateArray::Type type, std::size_t cols) const {
    const auto it = arrays_.find(name);
    if (it == arrays_.end()) throw InputError("checkpoint: no array " + name);
    if (it->second.type != type || it->second.cols != cols ||
        it->second.bytes.size() != it->second.rows * it->second.cols * element_size(type))
      throw InputError("checkpoint: array " + name + " has another type or shape than this build reads");
    return it->second;
  }
  std::map<std::string, StateArray> arrays_;
};

// One list of fields serves saving and restoring: a function fields(io, object) calls io(name,
// member) for each member, and StateWriter puts them while StateReader gets them back (scalars
// as one-element arrays, bools as bytes).
struct StateWriter {
  StateArchive& archive;
  template <class T> void operator()(const std::string& name, const std::vector<T>& v) const { archive.put(name, v); }
  void operator()(const std::string& name, const std::vector<Vec3>& v) const { archive.put(name, v); }
  void operator()(const std::string& name, const Vec3& v) const { archive.put_scalar(name, v); }
  void operator()(const std::string& name, bool v) const { archive.put_scalar(name, static_cast<std::uint8_t>(v)); }
  template <class T, class = std::enable_if_t<std::is_arithmetic_v<T>>>
  void operator()(const std::string& name, const T& v) const {
    archive.put_scalar(name, v);
  }
};

struct StateReader {
  const StateArchive& archive;
  template <class T> void operator()(const std::string& name, std::vector<T>& v) const { archive.get(name, v); }
  void operator()(const std::string& name, std::vector<Vec3>& v) const { archive.get(name, v); }
  void operator()(const std::string& name, Vec3& v) const { v = archive.vec3(name); }
  void operator()(const std::string& name, bool& v) const { v = archive.scalar<std::uint8_t>(name) != 0; }
  template <class T, class = std::enable_if_t<std::is_arithmetic_v<T>>>
  void operator()(const std::string& name, T& v) const {
    v = archive.scalar<T>(name);
  }
};

}  // namespace agglo
